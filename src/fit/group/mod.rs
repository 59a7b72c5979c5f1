//! Multiple fit: several shots share the aerodynamic terms, each keeps its own initial state
//! (the "multiple fit" of the range literature: Chapman & Kirk, "A method for extracting
//! aerodynamic coefficients from free-flight data", *AIAA J.* 8(4), 1970; Yates & Chapman,
//! NASA TM-103921, 1992).
//!
//! One joint weighted least-squares problem with the same solver. The Jacobian is block-sparse
//! (each shot's residuals depend on the shared terms and its own state only): it is computed block
//! by block, so its cost grows linearly with the number of shots; the step and the covariance
//! eliminate each shot's states by Schur complement on the shared block ([`crate::fit::core::schur`]), and the
//! members' results share one linearisation and one covariance at the solution.

pub mod mach_trend;
pub mod repeatability;
pub mod start;

use crate::fit::assess::{assemble_member, FitLog, Member, Solution, Solved};
use crate::fit::build::{tables, Built, ProblemSpec, Stage};
use crate::fit::config::{FitConfig, StateParam, TermKey};
use crate::fit::core::problem::{AeroTerm, FitProblem};
use crate::fit::core::solver::{solve, LmOutcome, LmRun, SolveOptions};
use crate::fit::group::start::InformationStart;
use crate::fit::result::group::Consistency;
use crate::fit::result::group::{GroupFitResult, Repeatability};
use crate::fit::result::*;
use crate::fit::single::{fit_shot, FitError};
use crate::input::Shot;
use crate::physics::FlightContext;
use std::collections::BTreeSet;
use std::time::Instant;

/// Ratio of the group's χ² at its start (shared terms at the inverse-variance mean, states from
/// the single fits) to the sum of the members' single-fit χ² beyond which the members' states are
/// first refitted under the held shared start: 2 means the shared start adds more misfit than
/// the members' own fits have, i.e. it does not describe them.
pub const GROUP_STAGE_RATIO: f64 = 2.0;

/// Members' own terms a group fit in a wrong basin is retried from ([`GroupFit::retry_from_members`]): the
/// two that describe the group best held; each try costs about one group fit.
pub const MEMBER_RETRIES: usize = 2;

/// A start of the joint fit.
struct SharedStart {
    /// How it was made, in words (the result's start method names it).
    name: &'static str,
    /// The shared terms, in the order of the free terms.
    terms: Vec<f64>,
    /// The members' states (SI).
    states: Vec<[f64; 12]>,
}

/// The group's start, in words: the shared terms it started from, and whether it was fitted again
/// from a member's own terms ([`GroupFit::retry_from_members`]).
fn start_method(n: usize, shared: &str, retried: bool) -> String {
    format!(
        "multiple fit of {n} shots started from their single fits (shared terms: {shared}{})",
        if retried {
            "; in a wrong basin from it, fitted again from a member's own terms"
        } else {
            ""
        }
    )
}

/// Whether the group fits the members' spins: some member's single fit estimated its spin (roll
/// not measured, none given: [`crate::fit::result::SpinStart`]) and every member without roll
/// data did (a member whose spin the group would hold at 0 is not a spinner of the series).
fn spins_estimated(shots: &[&Shot], singles: &[FitResult]) -> bool {
    let rolls = |s: &Shot| s.count(crate::input::Channel::Roll) >= 2;
    singles.iter().any(|f| f.start.spin.is_some())
        && shots
            .iter()
            .zip(singles)
            .all(|(s, f)| rolls(s) || f.start.spin.is_some())
}

/// Whether a fit result holds a value of every initial-state parameter.
fn has_every_state(fit: &FitResult) -> bool {
    StateParam::ALL
        .iter()
        .all(|p| fit.initial_state.get(p.name()).is_some())
}

/// Fit `shots` together. `singles` are their single-shot fits (same order) used as starts; any that
/// is missing (or lacks an initial-state value) is computed. Shots need not share a facility or
/// atmosphere.
///
/// The stages: the members' single fits ([`member_fits`]); the shared start, the best of the
/// candidate means by the χ² with everything held ([`GroupFit::shared_start`]); the members'
/// states alone under it when it does not describe them ([`GroupFit::restage`]); everything free;
/// the members assessed with one Schur covariance; the group's flags ([`GroupFit::flags`]).
pub fn fit_group(
    name: &str,
    shots: &[&Shot],
    config: &FitConfig,
    singles: &[Option<FitResult>],
) -> Result<GroupFitResult, FitError> {
    let t0 = Instant::now();
    let starts = member_fits(shots, config, singles)?;
    let spin_fitted;
    let config = match spins_estimated(shots, &starts) && !config.settings.fit_roll {
        true => {
            spin_fitted = config.with_spin_fitted();
            &spin_fitted
        }
        false => config,
    };
    let (held_config, unreached, flows) = tables::hold_unreached_in_group(config, &starts);
    let config = &held_config;
    let ctxs: Vec<FlightContext> = shots.iter().map(|s| s.flight_context()).collect();
    let mach_ref = config.mach_ref.unwrap_or_else(|| {
        let m: f64 = starts
            .iter()
            .map(|s| 0.5 * (s.mach_range[0] + s.mach_range[1]))
            .sum::<f64>()
            / starts.len().max(1) as f64;
        (m * 100.0).round() / 100.0
    });
    let group = GroupFit {
        shots,
        ctxs: &ctxs,
        config,
        mach_ref,
        rejected: vec![BTreeSet::new(); shots.len()],
        starts: &starts,
    };
    let info = crate::fit::group::start::information_start(&starts, &config.free, mach_ref);
    let consistency = info.as_ref().map(|i| i.consistency);
    let (shared, held, start_chi2) = group.shared_start(info);
    let mut log = FitLog::default();
    let state_start = group.restage(&held, start_chi2, shared.states, &mut log);
    let (run, lay) = group.fit_from(&shared.terms, &state_start, &mut log);
    let (run, lay, retried) = group.retry_from_members(run, lay, &mut log);
    let start = StartInfo {
        method: start_method(shots.len(), shared.name, retried),
        candidates: vec![],
        winner: 0,
        spin: None,
    };
    // One exact linearisation and one (Schur) covariance for all members.
    let solved = Solved::new(&lay.problem, &run.p);
    let solution = Solution {
        problem: &lay.problem,
        run: &run,
        log: &log,
        start: &start,
        t0,
    };
    let members: Vec<FitResult> = shots
        .iter()
        .enumerate()
        .map(|(b, shot)| {
            let member = Member {
                shot,
                ctx: &ctxs[b],
                rejected: &group.rejected[b],
                block: b,
            };
            assemble_member(config, &solution, &member, solved.as_ref())
        })
        .collect();
    let Some(first) = members.first().cloned() else {
        return Err(FitError::TooFewMeasurements {
            shot: name.into(),
            residuals: 0,
            params: 0,
            terms: 0,
            states: 0,
        });
    };
    let (correlation, mut flags) =
        group.flags(&lay.problem, solved.as_ref(), &members, consistency);
    flags.extend(tables::not_identified_flag(&unreached, &flows));
    let repeatability = group.repeatability(&first, &correlation);
    let range = |f: &dyn Fn(&FitResult) -> [f64; 2]| {
        members
            .iter()
            .fold([f64::INFINITY, f64::NEG_INFINITY], |a, m| {
                let r = f(m);
                [a[0].min(r[0]), a[1].max(r[1])]
            })
    };
    Ok(GroupFitResult {
        tool: first.tool.clone(),
        name: name.to_string(),
        shots: shots.iter().map(|s| s.id.clone()).collect(),
        status: first.status,
        message: first.message.clone(),
        iterations: log.iterations(),
        mach_ref,
        chi2: first.chi2,
        n_residuals: first.n_residuals,
        n_free: first.n_free,
        dof: first.dof,
        reduced_chi2: first.reduced_chi2,
        coefficients: first.coefficients.clone(),
        correlation,
        flags,
        mach_range: range(&|m| m.mach_range),
        alpha_t_range_deg: range(&|m| m.alpha_t_range_deg),
        reynolds_range: range(&|m| m.reynolds_range),
        members,
        consistency,
        repeatability,
        priors: first.priors.clone(),
        prior_test: first.prior_test.clone(),
        elapsed_s: t0.elapsed().as_secs_f64(),
    })
}

/// The members' single fits, the starts of the group: those given, the others fitted. A single
/// fit is a start only with every initial-state value: one that lacks any (a result from
/// elsewhere) is not zero-filled; the shot is fitted alone first instead.
fn member_fits(
    shots: &[&Shot],
    config: &FitConfig,
    singles: &[Option<FitResult>],
) -> Result<Vec<FitResult>, FitError> {
    let mut starts = Vec::with_capacity(shots.len());
    for (i, shot) in shots.iter().enumerate() {
        match singles.get(i).and_then(|s| s.clone()) {
            Some(s) if has_every_state(&s) => starts.push(s),
            _ => starts.push(fit_shot(shot, config)?),
        }
    }
    Ok(starts)
}

/// The state values of a fit result, SI (present by [`member_fits`]: `fit_shot` writes every value).
fn state_of(s: &FitResult) -> [f64; 12] {
    let mut v = [0.0; 12];
    for (i, p) in StateParam::ALL.into_iter().enumerate() {
        if let Some(x) = s.initial_state.get(p.name()) {
            v[i] = p.to_si(x);
        }
    }
    v
}

/// What the stages of a multiple fit share.
struct GroupFit<'a> {
    shots: &'a [&'a Shot],
    ctxs: &'a [FlightContext],
    config: &'a FitConfig,
    mach_ref: f64,
    /// No cell is rejected in a group (the members' own fits rejected theirs).
    rejected: Vec<BTreeSet<(usize, crate::input::Channel)>>,
    /// The members' single fits.
    starts: &'a [FitResult],
}

impl GroupFit<'_> {
    fn spec(&self) -> ProblemSpec<'_> {
        ProblemSpec {
            shots: self.shots,
            ctxs: self.ctxs,
            config: self.config,
            mach_ref: self.mach_ref,
        }
    }

    fn options(&self) -> SolveOptions {
        SolveOptions::new(
            self.config.settings.max_iterations,
            self.config.settings.chi2_tolerance,
        )
    }

    /// The inverse-variance mean of the members' estimates of a term (converged ones with a σ;
    /// without any, the first estimate; without one, 0).
    fn inverse_variance_mean(&self, k: &TermKey) -> f64 {
        let (mut sw, mut swx, mut any) = (0.0, 0.0, None);
        for s in self.starts {
            if let Some(c) = s.term(&k.key()) {
                any.get_or_insert(c.value);
                if let (Some(sig), true) = (c.sigma, s.status.is_success()) {
                    if sig > 0.0 && sig.is_finite() {
                        sw += 1.0 / (sig * sig);
                        swx += c.value / (sig * sig);
                    }
                }
            }
        }
        if sw > 0.0 {
            swx / sw
        } else {
            any.unwrap_or(0.0)
        }
    }

    /// A term's start from `values` (in the order of the free terms), the inverse-variance mean
    /// for any other.
    fn term_fn<'s>(&'s self, values: &[f64]) -> impl Fn(&TermKey) -> f64 + 's {
        let values = values.to_vec();
        move |k: &TermKey| match self.config.free.iter().position(|f| f == k) {
            Some(i) => values[i],
            None => self.inverse_variance_mean(k),
        }
    }

    /// The shared terms held at a start, the members' states at theirs: the problem of the
    /// restaging, and the χ² by which the starts are compared.
    fn held_at(&self, terms: &dyn Fn(&TermKey) -> f64, states: &[[f64; 12]]) -> (Built, f64) {
        let mut held = self.spec().build(&Stage {
            free_terms: &[],
            zero_terms: &[],
            aero_start: terms,
            states,
            rejected: &self.rejected,
        });
        held.problem
            .aero_terms
            .extend(self.config.free.iter().map(|k| AeroTerm {
                key: *k,
                param: None,
                held: terms(k),
            }));
        let chi2 = held
            .problem
            .residuals(&held.p0)
            .map(|r| r.iter().map(|v| v * v).sum::<f64>())
            .unwrap_or(f64::INFINITY);
        (held, chi2)
    }

    /// Start candidates: the inverse-variance mean with the single-fit states, and the
    /// information-weighted mean with the states conditioned on it (module `group::start`), with
    /// and without that shift. The smallest χ² with everything held wins; ties keep the first.
    fn shared_start(&self, info: Option<InformationStart>) -> (SharedStart, Built, f64) {
        let state_start: Vec<[f64; 12]> = self.starts.iter().map(state_of).collect();
        let mut candidates = vec![SharedStart {
            name: "inverse-variance mean",
            terms: self
                .config
                .free
                .iter()
                .map(|k| self.inverse_variance_mean(k))
                .collect(),
            states: state_start.clone(),
        }];
        if let Some(info) = info {
            let conditioned = info
                .states
                .iter()
                .map(|x| {
                    let mut v = [0.0; 12];
                    for (i, p) in StateParam::ALL.into_iter().enumerate() {
                        v[i] = p.to_si(x[i]);
                    }
                    v
                })
                .collect();
            candidates.push(SharedStart {
                name: "information-weighted mean, states conditioned on it",
                terms: info.terms.clone(),
                states: conditioned,
            });
            candidates.push(SharedStart {
                name: "information-weighted mean",
                terms: info.terms,
                states: state_start,
            });
        }
        let (first_held, first_chi2) =
            self.held_at(&self.term_fn(&candidates[0].terms), &candidates[0].states);
        let (mut chosen, mut held, mut start_chi2) = (0, first_held, first_chi2);
        for (c, s) in candidates.iter().enumerate().skip(1) {
            let (h, chi2) = self.held_at(&self.term_fn(&s.terms), &s.states);
            if chi2 < start_chi2 {
                (chosen, held, start_chi2) = (c, h, chi2);
            }
        }
        (candidates.swap_remove(chosen), held, start_chi2)
    }

    /// The fit with every term free from shared terms `terms` (in the order of the free terms)
    /// and the members' states `states`; its run goes into `log`.
    fn fit_from(&self, terms: &[f64], states: &[[f64; 12]], log: &mut FitLog) -> (LmRun, Built) {
        let aero_start = self.term_fn(terms);
        let lay = self.spec().build(&Stage {
            free_terms: &self.config.free,
            zero_terms: &[],
            aero_start: &aero_start,
            states,
            rejected: &self.rejected,
        });
        let run = solve(&lay.problem, lay.p0.clone(), &self.options());
        log.push(&run);
        (run, lay)
    }

    /// A final fit that stopped in a wrong basin from the shared start ([`LmOutcome::NoProgress`]:
    /// no progress while χ²_ν is far above the noise), fitted again from each converged member's
    /// own terms in turn (their states restaged under them when needed), the best held
    /// χ² first, at most [`MEMBER_RETRIES`], until one converges; otherwise the lowest χ² is kept.
    /// The mean of poorly identified terms (a table's knots on single shots, σ's of several units)
    /// can be a model none of the members flies: on the two-cycle table twin of
    /// `tests/tables_calibration.rs` (seed 21) the mean's χ² held was 1.4e8 and the fit from it
    /// ended in a wrong basin (χ²_ν 2974). Only after that failure, so a group that converges is
    /// fitted as before (trying the members' starts first changed which start won in other
    /// campaigns and made three of them fail), and a group that reaches its iteration limit at a
    /// model mismatch (the widest Mach bin of `tests/data/basic-finner`) is not fitted three times.
    fn retry_from_members(&self, run: LmRun, lay: Built, log: &mut FitLog) -> (LmRun, Built, bool) {
        if run.outcome != LmOutcome::NoProgress {
            return (run, lay, false);
        }
        let chi2_of = |r: &LmRun| r.lin.as_ref().map_or(f64::INFINITY, |l| l.chi2());
        let states: Vec<[f64; 12]> = self.starts.iter().map(state_of).collect();
        let mut tries: Vec<(f64, Vec<f64>, Built)> = self
            .starts
            .iter()
            .filter(|m| m.status.is_success())
            .map(|m| {
                let terms: Vec<f64> = self
                    .config
                    .free
                    .iter()
                    .map(|k| {
                        m.term(&k.key())
                            .map_or(self.inverse_variance_mean(k), |c| c.value)
                    })
                    .collect();
                let (held, chi2) = self.held_at(&self.term_fn(&terms), &states);
                (chi2, terms, held)
            })
            .collect();
        tries.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut best = (run, lay, false);
        for (held_chi2, terms, held) in tries.into_iter().take(MEMBER_RETRIES) {
            let restaged = self.restage(&held, held_chi2, states.clone(), log);
            let (run, lay) = self.fit_from(&terms, &restaged, log);
            let converged = matches!(run.outcome, LmOutcome::Converged);
            if converged || chi2_of(&run) < chi2_of(&best.0) {
                best = (run, lay, true);
            }
            if converged {
                break;
            }
        }
        best
    }

    /// Each member's state alone under the shared start (the shared terms held). Members whose
    /// single fits disagree with the shared model (a Mach trend the model lacks, say) must first
    /// re-phase their own motion; with everything free at once that is a long crawl along a
    /// curved valley, while with the terms held the problem splits into small independent ones.
    /// Only when the shared start does not describe the members: its χ² beyond
    /// [`GROUP_STAGE_RATIO`] × their single fits' (a consistent group starts near its minimum, and
    /// the stage would only cost iterations). The run opens the fit's log.
    fn restage(
        &self,
        held: &Built,
        start_chi2: f64,
        states: Vec<[f64; 12]>,
        log: &mut FitLog,
    ) -> Vec<[f64; 12]> {
        let single_chi2: f64 = self.starts.iter().map(|s| s.chi2).sum();
        let needed = start_chi2 > GROUP_STAGE_RATIO * single_chi2;
        if !needed {
            return states;
        }
        let staged = solve(&held.problem, held.p0.clone(), &self.options());
        if staged.lin.is_none() {
            return states;
        }
        log.push(&staged);
        (0..self.shots.len())
            .map(|b| held.problem.state_params(b, &staged.p))
            .collect()
    }

    /// The members' scatter beyond their σ's (module `repeatability`), beside the joint fit's
    /// statistical σ's when it converged.
    fn repeatability(&self, first: &FitResult, correlation: &Correlation) -> Option<Repeatability> {
        let joint = first
            .status
            .is_success()
            .then_some((first.coefficients.as_slice(), correlation));
        repeatability::estimate(self.starts, &self.config.free, self.mach_ref, joint)
    }

    /// The shared-term correlation from the group covariance, and the group's flags: correlated
    /// shared terms, the members' outliers, a Mach trend the members disagree in, and a fit that
    /// did not converge with its likely cause.
    fn flags(
        &self,
        problem: &FitProblem,
        solved: Option<&Solved>,
        members: &[FitResult],
        consistency: Option<Consistency>,
    ) -> (Correlation, Vec<Flag>) {
        let config = self.config;
        let first = &members[0];
        let mut correlation = Correlation::default();
        // The priors bear on the shared terms: their conflict is the group's (each member has it).
        let mut flags: Vec<Flag> = first
            .flags
            .iter()
            .filter(|f| f.kind == FlagKind::PriorConflict)
            .cloned()
            .collect();
        if let Some(solved) = solved {
            let k = config.free.len();
            let cov = solved.leading(k, first.reduced_chi2.max(f64::MIN_POSITIVE));
            let full = cov.correlation();
            correlation.names = (0..k).map(|i| problem.params[i].name.clone()).collect();
            correlation.matrix = (0..k)
                .map(|i| (0..k).map(|j| full[(i, j)]).collect())
                .collect();
            for a in 0..k {
                for b in (a + 1)..k {
                    let r = full[(a, b)];
                    if r.abs() > config.settings.correlation_threshold {
                        flags.push(Flag {
                            kind: FlagKind::HighCorrelation,
                            message: format!("{} and {} are correlated at ρ = {r:+.3} even across the group; add shots at other amplitudes or fix one", correlation.names[a], correlation.names[b]),
                        });
                    }
                }
            }
        }
        for m in members {
            for f in &m.flags {
                if matches!(f.kind, FlagKind::Outlier | FlagKind::Rejected) {
                    flags.push(Flag {
                        kind: f.kind,
                        message: format!("{}: {}", m.shot, f.message),
                    });
                }
            }
        }
        // Members that disagree with the shared model in a trend with Mach (module `mach_trend`).
        flags.extend(crate::fit::group::mach_trend::mach_trend_flag(
            self.starts,
            first,
        ));
        if !matches!(first.status, FitStatus::Converged) {
            // Members that disagree beyond their σ's give the joint problem many poor local
            // minima (e.g. one pitch frequency for shots whose frequencies differ): say so, it
            // is the cause.
            let why = match consistency {
                Some(c) if c.inconsistent() => format!(
                    "; the members' single fits disagree on the shared terms (consistency χ² = {:.1} on {} dof, z = {:.1}): no one set of these terms describes them all, and the joint fit crawls among poor minima; free the missing terms or split the group",
                    c.chi2, c.dof, c.z
                ),
                _ => String::new(),
            };
            flags.push(Flag {
                kind: FlagKind::NotConverged,
                message: format!("{}{why}", first.message),
            });
        }
        (correlation, flags)
    }
}
