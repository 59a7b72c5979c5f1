//! Assembling a [`FitResult`] from a solved problem: the covariance and its σ's, intervals and
//! correlation, terms at a bound, near-singular directions, the flags with their remedies, and the
//! per-station residuals. Split from [`crate::fit::single`], which runs the stages of a fit.

pub mod priors;
pub mod stability;
pub mod trim;

use crate::fit::config::{FitConfig, StateParam, STATE_NAMES};
use crate::fit::core::problem::{outputs, FitProblem, Linearisation, ParamKind};
use crate::fit::core::schur::{ArrowCovariance, Arrowhead};
use crate::fit::core::solver::{LmOutcome, LmRun, NO_PROGRESS_ITERATIONS};
use crate::fit::core::uncertainty::{covariance, t_quantile_975, Covariance};
use crate::fit::result::*;
use crate::input::{Channel, Shot};
use crate::physics::eom::flow_angles;
use crate::physics::frames::wrap_pi;
use crate::physics::FlightContext;
use std::collections::BTreeSet;
use std::time::Instant;

/// Outlier threshold in units of the stated σ: `k·√max(1, χ²_ν)`, i.e. k of the *scaled* σ, so
/// that a model that misfits everywhere (χ²_ν ≫ 1, itself flagged) does not flag every station.
pub fn outlier_threshold(k: f64, reduced_chi2: f64) -> f64 {
    if reduced_chi2.is_finite() {
        k * reduced_chi2.max(1.0).sqrt()
    } else {
        k
    }
}

fn base_result(shot: &Shot, mach_ref: f64, ctx: &FlightContext, start: StartInfo) -> FitResult {
    let _ = ctx;
    FitResult {
        tool: format!("rangefit {}", env!("CARGO_PKG_VERSION")),
        shot: shot.id.clone(),
        shot_file: shot.path.display().to_string(),
        facility: shot.facility.name.clone(),
        status: FitStatus::SimulationFailed,
        message: String::new(),
        iterations: 0,
        mach_ref,
        chi2: f64::NAN,
        n_residuals: 0,
        n_free: 0,
        dof: 0,
        reduced_chi2: f64::NAN,
        coefficients: vec![],
        tables: vec![],
        initial_state: InitialStateEstimate {
            t_s: shot.observations.first().map(|o| o.t_s).unwrap_or(0.0),
            values: vec![],
        },
        residual_rms: ResidualRms::default(),
        correlation: Correlation::default(),
        flags: vec![],
        mach_range: [f64::NAN; 2],
        reynolds_range: [f64::NAN; 2],
        alpha_t_range_deg: [f64::NAN; 2],
        stations: vec![],
        rejected: vec![],
        start,
        history: vec![],
        body: shot.body,
        atmosphere: shot.atmosphere,
        gravity_m_s2: shot.facility.gravity_m_s2,
        elapsed_s: 0.0,
        stability: None,
        whiteness: None,
        selection: None,
        monte_carlo: None,
        trim: vec![],
        priors: vec![],
        prior_test: None,
    }
}

pub(crate) fn failed_result(
    shot: &Shot,
    _config: &FitConfig,
    mach_ref: f64,
    ctx: &FlightContext,
    start: StartInfo,
    why: &str,
    t0: Instant,
) -> FitResult {
    let mut r = base_result(shot, mach_ref, ctx, start);
    r.message = why.to_string();
    r.flags.push(Flag {
        kind: FlagKind::NotConverged,
        message: why.to_string(),
    });
    r.elapsed_s = t0.elapsed().as_secs_f64();
    r
}

/// Unit conversion of a state parameter for the result (rad → deg for angles).
pub fn state_to_result_unit(i: usize, v: f64) -> f64 {
    StateParam::ALL[i].from_si(v)
}

/// Whether each parameter of `problem` is at one of its bounds at `p`.
fn bound_flags(problem: &FitProblem, p: &[f64]) -> Vec<bool> {
    problem
        .params
        .iter()
        .zip(p)
        .map(|(q, v)| q.at_bound(*v))
        .collect()
}

/// Where the covariances of a solved problem come from.
#[derive(Debug, Clone)]
enum CovSource {
    /// Dense `JᵀJ` (one block, or a problem without the arrowhead structure).
    Dense(nalgebra::DMatrix<f64>),
    /// Block-arrowhead `JᵀJ` and its inverse blocks over the shared terms not at a bound.
    Arrow(Box<(Arrowhead, ArrowCovariance)>),
}

/// What every member result of a solved problem shares, computed once: the exact linearisation
/// at the solution and the information matrix (for a multiple fit its Schur-complement inverse,
/// [`crate::fit::core::schur`], so that assembling all members costs one linearisation and is linear in the
/// number of shots).
#[derive(Debug, Clone)]
pub(crate) struct Solved {
    lin: Linearisation,
    bound: Vec<bool>,
    cov: CovSource,
    /// With priors: the information of the scaled covariance and that of the data alone
    /// ([`priors`]).
    priors: Option<Box<PriorSources>>,
}

/// The two more information matrices of a fit with priors. The scaled covariance is
/// `(H_d/s² + H_p)⁻¹ = s²(H_d + s² H_p)⁻¹`: the data's σ's are scaled by their misfit, the priors'
/// are taken as stated (without priors it is `s² H_d⁻¹`, as always).
#[derive(Debug, Clone)]
struct PriorSources {
    /// `H_d + s² H_p`.
    scaled: CovSource,
    /// `H_d`.
    data: CovSource,
    /// The data's reduced χ² ([`data_scale`]).
    s2: f64,
}

/// The data's reduced χ² of a fit with priors, the scale `s²` of its covariance:
/// `χ²_d/(N − n + L_p)`, the stations' χ² over their effective degrees of freedom. The priors take
/// `L_p = Σ_i a_iᵀ C a_i/σ_i²` of the n parameters (the trace of the hat matrix over their rows, C
/// the unscaled posterior covariance: a prior the data do not inform takes a whole parameter, one
/// the data decide none), so that the expectation of `χ²_d` is `N − n + L_p` when the model fits;
/// the priors' own residuals are left out of it, and a prior that conflicts with the data does not
/// inflate the data's σ's (the conflict test says it instead). 1 without degrees of freedom.
fn data_scale(problem: &FitProblem, lin: &Linearisation, cov: &CovSource) -> f64 {
    let k = problem
        .aero_terms
        .iter()
        .filter(|a| a.param.is_some())
        .count();
    let c = cov.leading(k, 1.0);
    let lever: f64 = problem
        .priors
        .iter()
        .map(|q| {
            let mut v = 0.0;
            for &(a, wa) in &q.weights {
                for &(b, wb) in &q.weights {
                    if a < k && b < k {
                        v += wa * wb * c.crb[(a, b)];
                    }
                }
            }
            v / (q.sigma * q.sigma)
        })
        .sum();
    let n_data = problem.n_data_residuals() as f64;
    let dof = n_data - problem.n_params() as f64 + lever;
    let chi2: f64 = lin.r[..problem.n_data_residuals()]
        .iter()
        .map(|v| v * v)
        .sum();
    if dof > 0.0 && (chi2 / dof).is_finite() {
        chi2 / dof
    } else {
        1.0
    }
}

impl CovSource {
    /// The information matrix of `lin` in the form the problem allows.
    fn of(problem: &FitProblem, lin: &Linearisation, bound: &[bool]) -> CovSource {
        let arrow = if problem.blocks.len() > 1 {
            Arrowhead::new(problem, lin)
        } else {
            None
        };
        match arrow {
            Some(a) => {
                let keep: Vec<usize> = a.shared.iter().copied().filter(|&i| !bound[i]).collect();
                let c = a.covariance(&keep);
                CovSource::Arrow(Box::new((a, c)))
            }
            None => CovSource::Dense(lin.normal_equations(problem.n_params()).0),
        }
    }

    /// Covariance over the free parameters not at a bound that block `block`'s result uses
    /// (dense: all of them; arrowhead: the shared terms and the block's own states), scaled by
    /// `s2`.
    fn member(&self, bound: &[bool], block: usize, s2: f64) -> Covariance {
        match self {
            CovSource::Dense(h) => {
                let index: Vec<usize> = (0..h.nrows()).filter(|i| !bound[*i]).collect();
                covariance(h, &index, s2)
            }
            CovSource::Arrow(ac) => ac.1.member(block, s2),
        }
    }

    /// Covariance of the parameters `0..k` (the shared terms, bound ones included) from the whole
    /// information matrix, scaled by `s2`.
    fn leading(&self, k: usize, s2: f64) -> Covariance {
        match self {
            CovSource::Dense(h) => {
                let all: Vec<usize> = (0..h.nrows()).collect();
                let c = covariance(h, &all, s2);
                let crb = c.crb.view((0, 0), (k, k)).into_owned();
                let scaled = c.scaled.view((0, 0), (k, k)).into_owned();
                Covariance {
                    index: (0..k).collect(),
                    crb,
                    scaled,
                    ..c
                }
            }
            CovSource::Arrow(ac) => {
                let (a, c) = &**ac;
                let full;
                let c = if c.shared.len() == a.shared.len() {
                    c
                } else {
                    full = a.covariance(&a.shared);
                    &full
                };
                let sb = c.shared_block(s2);
                let pick: Vec<usize> = (0..k)
                    .map(|i| sb.index.iter().position(|&j| j == i).unwrap_or(usize::MAX))
                    .collect();
                let at = |m: &nalgebra::DMatrix<f64>, x: usize, y: usize| {
                    if pick[x] == usize::MAX || pick[y] == usize::MAX {
                        0.0
                    } else {
                        m[(pick[x], pick[y])]
                    }
                };
                let crb = nalgebra::DMatrix::from_fn(k, k, |x, y| at(&sb.crb, x, y));
                let scaled = nalgebra::DMatrix::from_fn(k, k, |x, y| at(&sb.scaled, x, y));
                Covariance {
                    index: (0..k).collect(),
                    crb,
                    scaled,
                    ..sb
                }
            }
        }
    }
}

impl Solved {
    /// Linearise `problem` exactly (the accurate Jacobian) at `p` and prepare the covariance;
    /// `None` when the model cannot be simulated there.
    pub(crate) fn new(problem: &FitProblem, p: &[f64]) -> Option<Solved> {
        let lin = problem.clone().exact().linearise(p).ok()?;
        let bound = bound_flags(problem, p);
        let cov = CovSource::of(problem, &lin, &bound);
        let priors = (lin.n_prior > 0).then(|| {
            let s2 = data_scale(problem, &lin, &cov);
            Box::new(PriorSources {
                scaled: CovSource::of(problem, &lin.priors_weighted(s2.sqrt()), &bound),
                data: CovSource::of(problem, &lin.data_only(), &bound),
                s2,
            })
        });
        Some(Solved {
            lin,
            bound,
            cov,
            priors,
        })
    }

    /// [`Solved::new`] with the dense information matrix whatever the structure (the assembly
    /// before the Schur path; for tests).
    #[cfg(test)]
    pub(crate) fn new_dense(problem: &FitProblem, p: &[f64]) -> Option<Solved> {
        let lin = problem.clone().exact().linearise(p).ok()?;
        let h = lin.normal_equations(problem.n_params()).0;
        Some(Solved {
            bound: bound_flags(problem, p),
            lin,
            cov: CovSource::Dense(h),
            priors: None,
        })
    }

    /// The covariance of block `block`'s result, scaled by `s2` ([`CovSource::member`]; with
    /// priors the scaled part is [`PriorSources::scaled`]'s).
    fn member(&self, block: usize, s2: f64) -> Covariance {
        let base = self.cov.member(&self.bound, block, s2);
        match &self.priors {
            None => base,
            Some(ps) => Covariance {
                crb: base.crb,
                ..ps.scaled.member(&self.bound, block, s2)
            },
        }
    }

    /// The covariance of the data alone for block `block`, scaled by `s2`; `None` without priors.
    fn data_member(&self, block: usize, s2: f64) -> Option<Covariance> {
        self.priors
            .as_ref()
            .map(|ps| ps.data.member(&self.bound, block, s2))
    }

    /// Covariance of the parameters `0..k` (the shared terms, bound ones included) from the whole
    /// information matrix, scaled by `s2`, for the group's shared-term correlation.
    pub(crate) fn leading(&self, k: usize, s2: f64) -> Covariance {
        let base = self.cov.leading(k, s2);
        match &self.priors {
            None => base,
            Some(ps) => Covariance {
                crb: base.crb,
                ..ps.scaled.leading(k, s2)
            },
        }
    }
}

/// The iterations of a fit over all its solver runs, numbered by one rule: the log opens with the
/// first run's start (iteration 0), and each run adds its accepted steps after its own start,
/// numbered on from the log's last record (a run's start is where the previous run ended, or that
/// point rebuilt for the next stage: recorded once). [`FitLog::iterations`] is the last number, so
/// the result's `iterations` is what its `history` shows. The start candidates that lose are not
/// in the log (their stage-1 χ² is in the result's `start` block).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FitLog {
    history: Vec<IterationRecord>,
}

impl FitLog {
    /// Add a solver run.
    pub fn push(&mut self, run: &LmRun) {
        let skip = usize::from(!self.history.is_empty());
        let base = self.iterations();
        for (k, h) in run.history.iter().skip(skip).enumerate() {
            self.history.push(IterationRecord {
                iteration: if skip == 0 { k } else { base + k + 1 },
                ..h.clone()
            });
        }
    }

    /// χ² after the last recorded step.
    pub fn last_chi2(&self) -> Option<f64> {
        self.history.last().map(|h| h.chi2)
    }

    /// Accepted steps recorded.
    pub fn iterations(&self) -> usize {
        self.history.last().map_or(0, |h| h.iteration)
    }

    /// The records, iteration 0 first.
    pub fn history(&self) -> &[IterationRecord] {
        &self.history
    }
}

/// A solved problem and how it was reached: the problem, the solver's last run, the log of the
/// whole fit, the start and when the fit began.
pub(crate) struct Solution<'a> {
    /// The problem solved (one block per shot).
    pub problem: &'a FitProblem,
    /// The last solver run (its point is the solution).
    pub run: &'a LmRun,
    /// Every run of the fit.
    pub log: &'a FitLog,
    /// How the fit was started.
    pub start: &'a StartInfo,
    /// When the fit began (its elapsed time).
    pub t0: Instant,
}

/// One shot of a solved problem: its block and what the result reports of it.
pub(crate) struct Member<'a> {
    /// The shot.
    pub shot: &'a Shot,
    /// Its flight context.
    pub ctx: &'a FlightContext,
    /// Its rejected cells.
    pub rejected: &'a BTreeSet<(usize, Channel)>,
    /// Its block in the problem.
    pub block: usize,
}

/// Assemble the result of one member of a solved problem (the whole fit when single).
pub(crate) fn assemble(config: &FitConfig, solution: &Solution, member: &Member) -> FitResult {
    let solved = Solved::new(solution.problem, &solution.run.p);
    assemble_member(config, solution, member, solved.as_ref())
}

/// [`assemble`] from the shared part `solved` computed once for all members ([`Solved::new`];
/// `None` when the model could not be simulated at the solution).
pub(crate) fn assemble_member(
    config: &FitConfig,
    solution: &Solution,
    member: &Member,
    solved: Option<&Solved>,
) -> FitResult {
    let Solution {
        problem,
        run,
        log,
        start,
        t0,
    } = *solution;
    let Member {
        shot,
        ctx,
        rejected,
        block,
    } = *member;
    let iterations = log.iterations();
    let start = start.clone();
    let mut r = base_result(shot, problem.mach_ref, ctx, start);
    r.iterations = iterations;
    r.history = log.history().to_vec();
    let p = &run.p;
    let Some(solved) = solved else {
        r.message = "the model could not be simulated at the solution".into();
        r.elapsed_s = t0.elapsed().as_secs_f64();
        return r;
    };
    let lin = &solved.lin;
    let n = problem.n_params();
    let m = lin.r.len();
    r.chi2 = lin.chi2();
    r.n_residuals = m;
    r.n_free = n;
    r.dof = m.saturating_sub(n);
    r.reduced_chi2 = match &solved.priors {
        // With priors: the stations' χ² over their effective degrees of freedom.
        Some(ps) => ps.s2,
        None if r.dof > 0 => r.chi2 / r.dof as f64,
        None => f64::NAN,
    };
    let bound = &solved.bound;
    let s2 = if r.reduced_chi2.is_finite() {
        r.reduced_chi2
    } else {
        1.0
    };
    let cov = solved.member(block, s2);
    fill_coefficients(&mut r, problem, p, bound, &cov);
    priors::fill_priors(&mut r, problem, p, solved, &cov, block, s2);
    fill_state(&mut r, problem, p, block, &cov);
    fill_correlation(
        &mut r,
        problem,
        &cov,
        block,
        config.settings.correlation_threshold,
    );
    report_singular(&mut r, &cov, problem);

    // Residuals per station and ranges.
    let threshold = outlier_threshold(config.settings.outlier_sigma, r.reduced_chi2);
    fill_stations(&mut r, shot, problem, p, block, rejected, threshold);
    r.stability = crate::fit::assess::stability::stability_block(problem, p, &cov, block, &r);
    r.trim = trim::trims(problem, p, &cov, block, &r);
    fill_status(&mut r, run.outcome, cov.singular, iterations, config);
    chi2_flags(&mut r);
    r.elapsed_s = t0.elapsed().as_secs_f64();
    r
}

/// The scaled (or, with `crb`, the unscaled Cramér–Rao) σ of parameter `i`; `None` when the
/// covariance leaves it out (at a bound).
fn sigma_of(cov: &Covariance, i: usize, crb: bool) -> Option<f64> {
    cov.index.iter().position(|&k| k == i).map(|k| {
        if crb {
            cov.crb[(k, k)].max(0.0).sqrt()
        } else {
            cov.scaled[(k, k)].max(0.0).sqrt()
        }
    })
}

/// The coefficients, free terms then held ones, with their σ's and 95 % intervals; a flag for
/// each term at a bound.
fn fill_coefficients(
    r: &mut FitResult,
    problem: &FitProblem,
    p: &[f64],
    bound: &[bool],
    cov: &Covariance,
) {
    let t975 = t_quantile_975(r.dof);
    r.tables = problem.tables.iter().map(|g| (**g).clone()).collect();
    for term in &problem.aero_terms {
        let k = &term.key;
        let (value, sigma, crb, fixed, atb) = match term.param {
            Some(i) => (
                p[i],
                sigma_of(cov, i, false),
                sigma_of(cov, i, true),
                false,
                bound[i],
            ),
            None => (term.held, None, None, true, false),
        };
        r.coefficients.push(CoefficientEstimate {
            name: k.name(),
            key: k.key(),
            coefficient: k.coefficient,
            alpha_form: k.alpha_form,
            alpha_power: k.alpha_power,
            mach_power: k.mach_power,
            alpha_deg: k.knot.map(|n| n.alpha_deg()),
            mach: k.knot.and_then(|n| n.mach()),
            value,
            sigma,
            sigma_crb: crb,
            ci95: sigma.map(|s| [value - t975 * s, value + t975 * s]),
            fixed,
            at_bound: atb,
            sigma_colored: None,
            sigma_data: None,
        });
        if atb {
            r.flags.push(Flag {
                kind: FlagKind::AtBound,
                message: format!(
                    "{} = {value:.6} is at a bound; left out of the covariance",
                    k.key()
                ),
            });
        }
    }
}

/// Block `block`'s initial state in result units with its σ's; a flag when roll is held.
fn fill_state(r: &mut FitResult, problem: &FitProblem, p: &[f64], block: usize, cov: &Covariance) {
    let s_all = problem.state_params(block, p);
    let blk = &problem.blocks[block];
    for i in 0..12 {
        let (sigma, fixed) = match blk.state_param[i] {
            Some(j) => (
                sigma_of(cov, j, false).map(|s| state_to_result_unit(i, s)),
                false,
            ),
            None => (None, true),
        };
        r.initial_state.values.push(StateEstimate {
            name: STATE_NAMES[i].into(),
            value: state_to_result_unit(i, s_all[i]),
            sigma,
            fixed,
        });
    }
    if blk.state_param[6].is_none() && blk.state_param[9].is_none() {
        r.flags.push(Flag {
            kind: FlagKind::HeldState,
            message: format!(
                "roll not measured: roll angle held at {:.3} deg and spin at {:.3} rad/s (set [initial] roll_deg/p_rad_s, or settings.fit_roll = true)",
                s_all[6].to_degrees(),
                s_all[9]
            ),
        });
    }
}

/// Correlation of the aero terms and block `block`'s own state; a flag for each pair beyond
/// `threshold`.
fn fill_correlation(
    r: &mut FitResult,
    problem: &FitProblem,
    cov: &Covariance,
    block: usize,
    threshold: f64,
) {
    let full = cov.correlation();
    let keep: Vec<usize> = (0..cov.index.len())
        .filter(|&k| match problem.params[cov.index[k]].kind {
            ParamKind::Aero(_) => true,
            ParamKind::State { block: b, .. } => b == block,
        })
        .collect();
    let corr = nalgebra::DMatrix::from_fn(keep.len(), keep.len(), |i, j| full[(keep[i], keep[j])]);
    r.correlation = Correlation {
        names: keep
            .iter()
            .map(|&k| problem.params[cov.index[k]].name.clone())
            .collect(),
        matrix: (0..corr.nrows())
            .map(|i| (0..corr.ncols()).map(|j| corr[(i, j)]).collect())
            .collect(),
    };
    for a in 0..corr.nrows() {
        for b in (a + 1)..corr.ncols() {
            if corr[(a, b)].abs() > threshold {
                let (na, nb) = (&r.correlation.names[a], &r.correlation.names[b]);
                r.flags.push(Flag {
                    kind: FlagKind::HighCorrelation,
                    message: format!(
                        "{na} and {nb} are correlated at ρ = {:+.3}: the data barely separate them; fix one (e.g. [fixed] from another shot) or fit several shots together (campaign group)",
                        corr[(a, b)]
                    ),
                });
            }
        }
    }
}

/// The status from how the solver ended, the status in words (written here only), and for a fit
/// that did not converge, the start candidate it came from and a flag.
fn fill_status(
    r: &mut FitResult,
    outcome: LmOutcome,
    singular: bool,
    iterations: usize,
    config: &FitConfig,
) {
    r.status = match outcome {
        LmOutcome::Converged if singular => FitStatus::Singular,
        LmOutcome::Converged => FitStatus::Converged,
        LmOutcome::MaxIterations => FitStatus::MaxIterations,
        LmOutcome::Stalled => FitStatus::Stalled,
        LmOutcome::SimulationFailed => FitStatus::SimulationFailed,
        LmOutcome::NoProgress => FitStatus::NoProgress,
        LmOutcome::TimeLimit => FitStatus::TimeLimit,
        // Only raced start candidates give up, and a fit is never assembled from one.
        LmOutcome::Abandoned => FitStatus::NoProgress,
    };
    r.message = match r.status {
        FitStatus::Converged => format!("converged in {iterations} iterations"),
        FitStatus::Singular => "converged, but the information matrix is singular: some parameters are not determined by these data".into(),
        FitStatus::MaxIterations => format!("stopped at the iteration limit ({}) before convergence", config.settings.max_iterations),
        FitStatus::Stalled => "stalled: no step lowers χ² further, but the convergence test was not met".into(),
        FitStatus::SimulationFailed => "the model could not be simulated".into(),
        FitStatus::NoProgress => format!(
            "stopped: χ² fell by less than {:.0e} relative over {NO_PROGRESS_ITERATIONS} iterations while χ²_ν = {:.2} (far above the noise): a wrong basin",
            crate::fit::core::solver::NO_PROGRESS_RELATIVE,
            r.reduced_chi2
        ),
        FitStatus::TimeLimit => format!(
            "stopped at the time limit ({} s, settings.time_limit_s) before convergence",
            config.settings.time_limit_s
        ),
        // Set after the assessment (fit::single, a fit about a trim); not an outcome of the solver.
        FitStatus::Misfit => format!(
            "converged at χ²_ν = {:.2}, far above the noise",
            r.reduced_chi2
        ),
    };
    if !matches!(r.status, FitStatus::Converged | FitStatus::Singular) {
        // Say which start (and so which arm pair / frequency) the failed fit came from.
        if let Some(c) = r.start.candidates.get(r.start.winner) {
            r.message = format!(
                "{}; from start candidate {} of {} ({}; χ² after the staged fit {})",
                r.message,
                r.start.winner + 1,
                r.start.candidates.len(),
                c.label,
                c.chi2_stage1
                    .map(|v| format!("{v:.1}"))
                    .unwrap_or_else(|| "—".into())
            );
        }
        r.flags.push(Flag {
            kind: FlagKind::NotConverged,
            message: r.message.clone(),
        });
    }
}

/// A χ²_ν flag: the model does not describe the data, or the stated σ's do not match them.
fn chi2_flags(r: &mut FitResult) {
    if r.reduced_chi2.is_finite() && r.dof > 10 {
        // χ²_ν beyond 1 ± 4·sqrt(2/ν) (4σ of its sampling distribution) means the stated σ's or the
        // model do not describe the data.
        let band = 4.0 * (2.0 / r.dof as f64).sqrt();
        if r.reduced_chi2 > crate::fit::core::solver::HOPELESS_REDUCED_CHI2 {
            r.flags.push(Flag {
                kind: FlagKind::Chi2,
                message: format!(
                    "reduced χ² = {:.3}: the model does not describe the data (residuals {:.1}× the stated σ's); free the missing terms (nonlinear α_t or Mach terms), check held values (spin, fixed terms, initial state) and the start candidates; the scaled σ's are a lower bound",
                    r.reduced_chi2,
                    r.reduced_chi2.sqrt()
                ),
            });
        } else if (r.reduced_chi2 - 1.0).abs() > band {
            r.flags.push(Flag {
                kind: FlagKind::Chi2,
                message: format!(
                    "reduced χ² = {:.3} is outside 1 ± {band:.2}: the stated σ's or the model do not match the data; the scaled σ's account for it",
                    r.reduced_chi2
                ),
            });
        }
    }
}

/// Flag a (near-)singular information matrix, naming the weakest combination.
pub fn report_singular(r: &mut FitResult, cov: &Covariance, problem: &FitProblem) {
    if cov.near_singular() {
        let names = cov.weakest_direction(|i| problem.params[i].name.clone());
        r.flags.push(Flag {
            kind: FlagKind::NearSingular,
            message: format!(
                "information matrix condition {:.2e}: the weakest direction is {}; fix one of these terms or fit several shots together",
                cov.condition, names
            ),
        });
    }
}

/// Fill per-station residuals, RMS and ranges of block `b` of `problem` at `p`.
pub fn fill_stations(
    r: &mut FitResult,
    shot: &Shot,
    problem: &FitProblem,
    p: &[f64],
    b: usize,
    rejected: &BTreeSet<(usize, Channel)>,
    outlier_sigma: f64,
) {
    let Ok((states, _)) = problem.simulate_block(b, p) else {
        return;
    };
    let ctx = problem.blocks[b].ctx;
    let mut sums = [0.0f64; 6];
    let mut counts = [0usize; 6];
    let (mut mach, mut re, mut al) = (
        [f64::INFINITY, f64::NEG_INFINITY],
        [f64::INFINITY, f64::NEG_INFINITY],
        [f64::INFINITY, f64::NEG_INFINITY],
    );
    for (i, (o, y)) in shot.observations.iter().zip(&states).enumerate() {
        let out = outputs(y);
        let fa = flow_angles(y, &ctx);
        let mut st = StationResidual {
            station: o.station.clone(),
            t_s: o.t_s,
            x_model_m: y[0],
            residual: [None; 6],
            normalized: [None; 6],
            sigma: [0.0; 6],
            flagged: vec![],
            rejected: vec![],
            alpha_t_deg: fa.alpha_t_rad.to_degrees(),
            mach: fa.mach,
        };
        for c in Channel::ALL {
            let k = c.index();
            let unit = if c.is_angle() {
                180.0 / std::f64::consts::PI
            } else {
                1000.0
            };
            st.sigma[k] = o.sigma[k] * unit;
            if let Some(v) = o.get(c) {
                let model = match c {
                    Channel::X => out[0],
                    Channel::Y => out[1],
                    Channel::Z => out[2],
                    Channel::Pitch => out[3],
                    Channel::Yaw => out[4],
                    Channel::Roll => out[5],
                };
                let d = if c.is_angle() {
                    wrap_pi(v - model)
                } else {
                    v - model
                };
                let z = d / o.sigma[k];
                st.residual[k] = Some(d * unit);
                st.normalized[k] = Some(z);
                if rejected.contains(&(i, c)) {
                    st.rejected.push(c.column().to_string());
                    r.rejected.push(format!("{}:{}", o.station, c.column()));
                } else {
                    sums[k] += (d * unit).powi(2);
                    counts[k] += 1;
                    if z.abs() > outlier_sigma {
                        st.flagged.push(c.column().to_string());
                    }
                }
            }
        }
        if !st.flagged.is_empty() {
            r.flags.push(Flag {
                kind: FlagKind::Outlier,
                message: format!(
                    "station {} (line {}): {} beyond {outlier_sigma:.1}σ",
                    o.station,
                    o.line,
                    st.flagged.join(", ")
                ),
            });
        }
        mach = [mach[0].min(fa.mach), mach[1].max(fa.mach)];
        let rey = ctx.reynolds(fa.speed_m_s);
        re = [re[0].min(rey), re[1].max(rey)];
        let a = fa.alpha_t_rad.to_degrees();
        al = [al[0].min(a), al[1].max(a)];
        r.stations.push(st);
    }
    if !r.rejected.is_empty() {
        r.flags.push(Flag {
            kind: FlagKind::Rejected,
            message: format!("left out as outliers: {}", r.rejected.join(", ")),
        });
    }
    r.residual_rms = ResidualRms::from_sums(&sums, &counts);
    r.mach_range = mach;
    r.reynolds_range = re;
    r.alpha_t_range_deg = al;
}

#[cfg(test)]
mod log_tests {
    use super::*;

    fn run(chi2: &[f64]) -> LmRun {
        LmRun {
            p: vec![],
            outcome: LmOutcome::Converged,
            iterations: chi2.len(),
            history: chi2
                .iter()
                .enumerate()
                .map(|(k, &c)| IterationRecord {
                    iteration: k,
                    chi2: c,
                    lambda: 1e-3,
                })
                .collect(),
            lin: None,
        }
    }

    /// Runs stitched into one log: the first run's start, then each run's steps after its own
    /// start, numbered on; `iterations` is the last number; an empty run adds nothing.
    #[test]
    fn the_log_numbers_every_step_once() {
        let mut log = FitLog::default();
        log.push(&run(&[]));
        assert_eq!(log.iterations(), 0);
        log.push(&run(&[100.0, 50.0, 40.0]));
        log.push(&run(&[40.0, 30.0]));
        log.push(&run(&[28.0, 27.0, 26.5]));
        let numbers: Vec<usize> = log.history().iter().map(|h| h.iteration).collect();
        let chi2: Vec<f64> = log.history().iter().map(|h| h.chi2).collect();
        assert_eq!(numbers, [0, 1, 2, 3, 4, 5]);
        assert_eq!(chi2, [100.0, 50.0, 40.0, 30.0, 27.0, 26.5]);
        assert_eq!(log.iterations(), 5);
    }
}
