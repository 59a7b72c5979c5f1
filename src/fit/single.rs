//! Fitting one shot: build the problem, start automatically, solve in stages, assess.

use crate::fit::config::{FitConfig, StateParam, TermKey, STATE_NAMES};
use crate::fit::core::problem::FitProblem;
use crate::fit::core::solver::{solve, Abandon, LmOutcome, LmRun, SolveOptions};
use crate::fit::result::*;
use crate::fit::start::{check_channels, start_points, StartError, StartPoint};
use crate::input::{Channel, Shot};
use crate::physics::{Coefficient, FlightContext};
use std::collections::BTreeSet;
use std::time::Instant;

use crate::fit::assess::{assemble, failed_result, outlier_threshold, FitLog, Member, Solution};
use crate::fit::build::{cells_of, free_states, ProblemSpec, Stage};

/// Why a fit could not be set up (bad input for the requested model). A fit that runs but does not
/// converge is a [`FitStatus`], not an error.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FitError {
    /// The automatic start needs more data.
    #[error("{shot}: cannot start the fit: {source}")]
    Start {
        /// Shot file.
        shot: String,
        /// Cause.
        source: StartError,
    },
    /// Fewer residuals than free parameters.
    #[error("{shot}: too few measurements: {residuals} measured values for {params} free parameters ({terms} aerodynamic terms + {states} initial-state parameters); fix terms or add stations")]
    TooFewMeasurements {
        /// Shot file.
        shot: String,
        /// Residual count.
        residuals: usize,
        /// Free parameter count.
        params: usize,
        /// Free aero terms.
        terms: usize,
        /// Free state parameters.
        states: usize,
    },
    /// Fewer stations than the model needs to separate its terms.
    #[error("{shot}: {stations} stations with angles is too few for {terms} free aerodynamic terms (need at least {need})")]
    TooFewStations {
        /// Shot file.
        shot: String,
        /// Stations with pitch and yaw.
        stations: usize,
        /// Free aero terms.
        terms: usize,
        /// Needed.
        need: usize,
    },
}

/// Relative χ² tolerance of the staged (linear-terms) fit: it only supplies the start of the final
/// fit, which converges to the absolute tolerance. The linear model misfits a nonlinear body by
/// χ²_ν ~ 10–50, so its last iterations crawl by 1e-5 relative each toward a minimum that stage 2
/// leaves at once: within 1e-3 of its χ² is enough (2–5 fewer iterations per campaign shot, the
/// reference and twin results unchanged).
pub const STAGE1_RELATIVE_TOLERANCE: f64 = 1e-3;

/// A start candidate whose epicyclic fit leaves more than this multiple of the best candidate's
/// residual is not tried in 6-DoF: its frequency does not describe the angular motion.
pub const CANDIDATE_SCREEN: f64 = 20.0;

/// The start candidates race ([`Abandon`]): the first (the best epicyclic fit) runs its staged fit
/// in full, and each later one gives up once, after this many accepted steps, it is more than
/// [`RACE_RATIO`] times the best staged χ² so far and its rate of progress cannot bring it below
/// that within its budget. The candidate that wins reaches its basin in one or two steps (its χ²
/// falls by 10–300× in the first); a losing one crawls at 10–50× the winner's, spending several
/// times the winner's cost on trajectories the integrator finds hard.
pub const RACE_AFTER_ITERATIONS: usize = 1;
/// See [`RACE_AFTER_ITERATIONS`]: 10× the best χ² is far outside any noise band (a χ²_ν of 1 ± a
/// few tenths), so a candidate that far behind cannot be the same minimum.
pub const RACE_RATIO: f64 = 10.0;

/// A later start candidate's trajectory may take at most this many times the integration steps of
/// the best candidate's trajectory so far (else the simulation fails and, at the candidate's start,
/// so does the candidate): a wrong frequency that drives the rates away makes the integrator crawl
/// (measured: 7–17× the winner's steps on spinner twins whose wrong candidates have S_g < 0), while
/// the true motion of another candidate differs in frequency, and so in steps, by 2–4× at most.
pub const CANDIDATE_STEP_FACTOR: usize = 10;
/// The least step budget of a later candidate's trajectory, whatever the best one took.
pub const CANDIDATE_STEP_FLOOR: usize = 2_000;
/// A later start candidate still more than [`RACE_RATIO`] times behind the best one gives up
/// once its run has cost this many times the best candidate's run, in integration steps
/// ([`crate::fit::core::problem::FitProblem::cost`]: deterministic, unlike wall time). A candidate that
/// wins reaches its basin within a step or two, long before; one that stays far behind while its
/// trial points need many rejected, slow simulations (spinner twins: a wrong S_g < 0 arm) is cut.
pub const CANDIDATE_COST_FACTOR: usize = 5;

/// The linear terms a staged start fits first; a tricyclic (spinning) start adds the Magnus slope
/// and the roll damping, which set the arms' damping rates and the roll advance.
fn is_stage1(k: &TermKey, gyroscopic: bool) -> bool {
    k.mach_power == 0
        && (matches!(
            (k.coefficient, k.alpha_power),
            (Coefficient::CA, 0)
                | (Coefficient::CN, 1)
                | (Coefficient::Cm, 1)
                | (Coefficient::Cmqs, 0)
        ) || (gyroscopic
            && matches!(
                (k.coefficient, k.alpha_power),
                (Coefficient::Cnp, 1) | (Coefficient::Clp, 0)
            )))
}

fn start_value(k: &TermKey, sp: &StartPoint) -> f64 {
    if k.mach_power != 0 {
        return 0.0;
    }
    match (k.coefficient, k.alpha_power) {
        (Coefficient::CA, 0) => sp.ca0,
        (Coefficient::CN, 1) => sp.cna,
        (Coefficient::Cm, 1) => sp.cma,
        (Coefficient::Cmqs, 0) => sp.cmqs0,
        (Coefficient::Cnp, 1) => sp.cnpa,
        (Coefficient::Clp, 0) => sp.clp.unwrap_or(0.0),
        _ => 0.0,
    }
}

/// Mean Mach number over the stations, estimated from the start (V decays as e^{−ρSC_A s/(2m)}).
fn mean_mach(shot: &Shot, ctx: &FlightContext, sp: &StartPoint) -> f64 {
    let v0 = (sp.state[3].powi(2) + sp.state[4].powi(2) + sp.state[5].powi(2)).sqrt();
    let k = ctx.density_kg_m3 * ctx.area_m2 * sp.ca0 / (2.0 * ctx.mass_kg);
    let xs: Vec<f64> = shot
        .observations
        .iter()
        .filter_map(|o| o.get(Channel::X))
        .collect();
    if xs.is_empty() {
        return v0 / ctx.speed_of_sound_m_s;
    }
    let x0 = sp.state[0];
    xs.iter().map(|x| v0 * (-k * (x - x0)).exp()).sum::<f64>()
        / xs.len() as f64
        / ctx.speed_of_sound_m_s
}

/// Whether a shot can be fitted with a configuration: the checks [`fit_shot`] makes before it
/// starts, without fitting ([`check_channels`]: what the automatic start needs; then enough
/// measured values for the free parameters, and enough stations with angles for the free
/// aerodynamic terms). `rangefit check` runs exactly these, so it passes what `fit` accepts.
pub fn check_inputs(shot: &Shot, config: &FitConfig) -> Result<(), FitError> {
    check_channels(shot).map_err(|source| FitError::Start {
        shot: shot.path.display().to_string(),
        source,
    })?;
    check_counts(shot, config)
}

/// The counting half of [`check_inputs`].
fn check_counts(shot: &Shot, config: &FitConfig) -> Result<(), FitError> {
    let shot_name = || shot.path.display().to_string();
    let n_terms = config.free.len();
    let n_states = free_states(shot, config).iter().filter(|f| **f).count();
    let n_cells = cells_of(shot, &BTreeSet::new()).len();
    if n_cells <= n_terms + n_states {
        return Err(FitError::TooFewMeasurements {
            shot: shot_name(),
            residuals: n_cells,
            params: n_terms + n_states,
            terms: n_terms,
            states: n_states,
        });
    }
    let angle_stations = shot
        .observations
        .iter()
        .filter(|o| o.get(Channel::Pitch).is_some() && o.get(Channel::Yaw).is_some())
        .count();
    // Each station with both angles gives two equations; the epicyclic motion alone uses ~6
    // (two complex amplitudes, frequency, damping): leave at least one station per aero term.
    let need = n_terms + 4;
    if angle_stations < need {
        return Err(FitError::TooFewStations {
            shot: shot_name(),
            stations: angle_stations,
            terms: n_terms,
            need,
        });
    }
    Ok(())
}

/// Fit one shot with a configuration. `Err` only for a fit that cannot be set up.
pub fn fit_shot(shot: &Shot, config: &FitConfig) -> Result<FitResult, FitError> {
    let t_start = Instant::now();
    let deadline = Some(t_start + std::time::Duration::from_secs_f64(config.settings.time_limit_s));
    let shot_name = shot.path.display().to_string();
    let ctx = FlightContext::new(&shot.body, &shot.atmosphere, shot.facility.gravity_m_s2);
    let starts = start_points(shot, &ctx, config).map_err(|source| FitError::Start {
        shot: shot_name.clone(),
        source,
    })?;
    check_counts(shot, config)?;
    let n_cells = cells_of(shot, &BTreeSet::new()).len();
    let free_terms = config.free.clone();
    let free = free_states(shot, config);
    let mach_ref = config
        .mach_ref
        .unwrap_or_else(|| (mean_mach(shot, &ctx, &starts[0]) * 100.0).round() / 100.0);
    let gyroscopic = starts[0].gyroscopic;
    let stage1_terms: Vec<TermKey> = free_terms
        .iter()
        .copied()
        .filter(|k| is_stage1(k, gyroscopic))
        .collect();
    let later_terms: Vec<TermKey> = free_terms
        .iter()
        .copied()
        .filter(|k| !is_stage1(k, gyroscopic))
        .collect();
    let no_reject = vec![BTreeSet::new()];

    // Stage 1 from every candidate: linear terms + state; the rest held at zero.
    let mut candidates = vec![];
    let mut best: Option<(usize, f64, Vec<f64>, FitProblem)> = None;
    let mut best_converged = false;
    // Integration steps of the best candidate's trajectory (the later candidates' step budget).
    let mut best_steps: Option<usize> = None;
    // Integration steps the best candidate's staged fit cost (the later candidates' budget).
    let mut best_cost: Option<usize> = None;
    // The winning candidate's stage-1 run opens the fit's log.
    let mut log = FitLog::default();
    let best_ss = starts
        .iter()
        .map(|s| s.epicyclic_ss)
        .fold(f64::INFINITY, f64::min);
    for (ci, sp) in starts.iter().enumerate() {
        if ci > 0 && sp.epicyclic_ss > CANDIDATE_SCREEN * best_ss {
            candidates.push(StartCandidate {
                label: format!(
                    "{} (screened out: epicyclic residual {:.0}× the best)",
                    sp.label,
                    sp.epicyclic_ss / best_ss
                ),
                wavelength_m: sp.wavelength_m,
                chi2_stage1: None,
                iterations: None,
            });
            continue;
        }
        let mut state = sp.state;
        for (i, name) in STATE_NAMES.iter().enumerate() {
            if free[i] {
                if let Some(v) = config.initial.get(*name) {
                    state[i] = StateParam::ALL[i].to_si(*v);
                }
            }
        }
        let mut lay = ProblemSpec {
            shots: &[shot],
            ctxs: &[ctx],
            config,
            mach_ref,
        }
        .build(&Stage {
            free_terms: &stage1_terms,
            zero_terms: &later_terms,
            aero_start: &|k| start_value(k, sp),
            states: &[state],
            rejected: &no_reject,
        });
        // The winner continues on its problem as built, without the race's counter and budgets.
        let unraced = lay.problem.clone();
        // A later candidate races the best so far, on a step budget set by the best trajectory.
        let racing = config.settings.race_starts;
        let race = best.as_ref().filter(|_| racing).map(|b| Abandon {
            after_iterations: RACE_AFTER_ITERATIONS,
            best_chi2: b.1,
            ratio: RACE_RATIO,
            budget: config.settings.stage1_iterations,
            max_cost: best_cost.map(|c| CANDIDATE_COST_FACTOR * c.max(1)),
        });
        if racing {
            lay.problem.cost = Some(Default::default());
        }
        if let (None, Some(b), true) = (best_steps, &best, racing) {
            // Simulated once per new best, and only when a later candidate races it.
            best_steps =
                b.3.evaluate(&b.2)
                    .ok()
                    .map(|e| e.records.iter().map(|r| r.len()).sum::<usize>());
        }
        if let Some(steps) = best_steps {
            lay.problem.integrator.max_steps = lay
                .problem
                .integrator
                .max_steps
                .min((CANDIDATE_STEP_FACTOR * steps).max(CANDIDATE_STEP_FLOOR));
        }
        let run = if stage1_terms.is_empty() {
            LmRun {
                p: lay.p0.clone(),
                outcome: LmOutcome::Converged,
                iterations: 0,
                history: vec![],
                lin: None,
            }
        } else {
            solve(
                &lay.problem,
                lay.p0.clone(),
                &SolveOptions::new(
                    config.settings.stage1_iterations,
                    config.settings.chi2_tolerance,
                )
                .relative(STAGE1_RELATIVE_TOLERANCE)
                .until(deadline)
                .raced(race),
            )
        };
        let chi2 = run.lin.as_ref().map(|l| l.chi2()).or_else(|| {
            lay.problem
                .residuals(&run.p)
                .ok()
                .map(|r| r.iter().map(|v| v * v).sum())
        });
        let label = match (run.outcome, &race) {
            (LmOutcome::Abandoned, Some(r)) => format!(
                "{} (abandoned after {} iterations at {:.0}× the best χ²)",
                sp.label,
                run.history.len().saturating_sub(1),
                chi2.unwrap_or(f64::NAN) / r.best_chi2
            ),
            (LmOutcome::SimulationFailed, _) if run.iterations == 0 => format!(
                "{} (not simulated: {})",
                sp.label,
                lay.problem
                    .evaluate(&lay.p0)
                    .err()
                    .map_or("the model failed".to_string(), |e| e.to_string())
            ),
            _ => sp.label.clone(),
        };
        candidates.push(StartCandidate {
            label,
            wavelength_m: sp.wavelength_m,
            chi2_stage1: chi2,
            iterations: Some(run.iterations),
        });
        if let Some(c) = chi2 {
            if run.outcome != LmOutcome::Abandoned
                && c.is_finite()
                && best.as_ref().map(|b| c < b.1).unwrap_or(true)
            {
                best_cost = lay.problem.cost.as_ref().map(|_| lay.problem.cost_so_far());
                best = Some((ci, c, run.p.clone(), unraced));
                best_converged = run.outcome == LmOutcome::Converged;
                log = FitLog::default();
                log.push(&run);
                best_steps = None;
            }
        }
    }
    // The candidates are all single-arm or all tricyclic (start::GYROSCOPIC_PHASE_MIN_RAD).
    let method = if starts.iter().any(|sp| sp.gyroscopic) {
        "polynomial trajectory + tricyclic (linear-theory) scan over the fast- and slow-arm frequencies; staged 6-DoF fit of the linear terms from each candidate, lowest χ² wins"
    } else {
        "polynomial trajectory + epicyclic (linear-theory) scan over pitch frequency; staged 6-DoF fit of the linear terms from each candidate, lowest χ² wins"
    };
    let start_info = |winner: usize| StartInfo {
        method: method.into(),
        candidates: candidates.clone(),
        winner,
    };
    let Some((winner, _, p1, prob1)) = best else {
        return Ok(failed_result(
            shot,
            config,
            mach_ref,
            &ctx,
            start_info(0),
            "the model could not be simulated from any start",
            t_start,
        ));
    };

    // The winner continues its staged fit to convergence before the nonlinear terms are freed
    // (unless its candidate run already converged: continuing would only re-linearise).
    let p1 = if best_converged {
        p1
    } else {
        let run1 = solve(
            &prob1,
            p1,
            &SolveOptions::new(
                config.settings.max_iterations,
                config.settings.chi2_tolerance,
            )
            .relative(STAGE1_RELATIVE_TOLERANCE)
            .until(deadline),
        );
        log.push(&run1);
        run1.p
    };

    // Stage 2: every free term, from the stage-1 point.
    let state1 = prob1.state_params(0, &p1);
    let aero1 = prob1.aero(&p1);
    let aero_start = |k: &TermKey| aero1.term_value(k.coefficient, k.alpha_power, k.mach_power);
    let mut rejected = vec![BTreeSet::new()];
    let mut lay = ProblemSpec {
        shots: &[shot],
        ctxs: &[ctx],
        config,
        mach_ref,
    }
    .build(&Stage {
        free_terms: &free_terms,
        zero_terms: &[],
        aero_start: &aero_start,
        states: &[state1],
        rejected: &rejected,
    });
    let final_options = SolveOptions::new(
        config.settings.max_iterations,
        config.settings.chi2_tolerance,
    )
    .until(deadline);
    let mut run = solve(&lay.problem, lay.p0.clone(), &final_options);
    log.push(&run);

    // Outlier rejection: drop the worst cell beyond the threshold and refit, while allowed.
    if config.settings.reject_outliers {
        let max_rej = (config.settings.max_rejected_fraction * n_cells as f64).floor() as usize;
        while rejected[0].len() < max_rej {
            let Some(lin) = run.lin.as_ref() else { break };
            let (mut worst, mut wi) = (0.0, None);
            let dof = lin.r.len().saturating_sub(lay.problem.n_params()).max(1);
            let thr = outlier_threshold(config.settings.outlier_sigma, lin.chi2() / dof as f64);
            for (k, c) in lay.problem.blocks[0].cells.iter().enumerate() {
                let z = lin.r[k].abs();
                if z > thr && z > worst {
                    worst = z;
                    wi = Some((c.time_index, c.channel));
                }
            }
            let Some(cell) = wi else { break };
            rejected[0].insert(cell);
            let st = lay.problem.state_params(0, &run.p);
            let am = lay.problem.aero(&run.p);
            let a_start = |k: &TermKey| am.term_value(k.coefficient, k.alpha_power, k.mach_power);
            lay = ProblemSpec {
                shots: &[shot],
                ctxs: &[ctx],
                config,
                mach_ref,
            }
            .build(&Stage {
                free_terms: &free_terms,
                zero_terms: &[],
                aero_start: &a_start,
                states: &[st],
                rejected: &rejected,
            });
            run = solve(&lay.problem, lay.p0.clone(), &final_options);
            log.push(&run);
        }
    }
    let solution = Solution {
        problem: &lay.problem,
        run: &run,
        log: &log,
        start: &start_info(winner),
        t0: t_start,
    };
    let member = Member {
        shot,
        ctx: &ctx,
        rejected: &rejected[0],
        block: 0,
    };
    Ok(assemble(config, &solution, &member))
}
