//! Fitting one shot: build the problem, start automatically, solve in stages, assess.

use crate::fit::config::{FitConfig, StateParam, TermKey};
use crate::fit::core::problem::FitProblem;
use crate::fit::core::solver::{solve, Abandon, LmOutcome, LmRun, SolveOptions};
use crate::fit::result::*;
use crate::fit::start::{check_channels, start_points, StartError, StartPoint, TRIM_START_MIN_DEG};
use crate::input::{Channel, Shot};
use crate::physics::{Coefficient, FlightContext};
use std::collections::BTreeSet;
use std::time::Instant;

use crate::fit::assess::{assemble, failed_result, outlier_threshold, FitLog, Member, Solution};
use crate::fit::build::{cells_of, free_states, tables, Built, ProblemSpec, Stage};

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

/// A later start candidate more than this many times the best one's χ² (three orders of magnitude:
/// it would have to fall by 10–300× per step, as a winner does in its first step only, for several
/// steps in a row) gives up once its run has cost [`FAR_COST_FACTOR`] × the best candidate's run:
/// as much as the best one needed to reach its basin. Measured on spinner twins: a wrong arm
/// pairing at 7·10⁴× the best χ² spent its whole 5× budget on rejected trials in its first
/// iteration (SPIN-13: 0.28 of its 0.47 s).
pub const FAR_RATIO: f64 = 1000.0;
/// See [`FAR_RATIO`].
pub const FAR_COST_FACTOR: usize = 1;

/// The linear terms a staged start fits first; a tricyclic (spinning) start adds the Magnus slope
/// and the roll damping, which set the arms' damping rates and the roll advance. A table's knot is
/// never one (its key has α-power 0 like a constant term's): stage 1 fits the table's linear
/// stand-in ([`tables::stand_ins`]) with the table held at 0, a smooth polynomial problem.
/// A harmonic is matched by its multiple on purpose: near α_t = 0 `sin α ≈ α` and `cos 0α = 1`,
/// so `Cm.s1`, `CN.s1`, `Cnp.s1` are the linear slopes and `CA.c0`, `Cmqs.c0`, `Clp.c0` the
/// constants the linear start estimates (the wrong kinds, `Cm.c1` or `CA.s1`, never reach here:
/// [`TermKey::form_error`]).
fn is_stage1(k: &TermKey, gyroscopic: bool) -> bool {
    k.knot.is_none()
        && k.mach_power == 0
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
    if let Some(v) = sp.term_start(k) {
        return v;
    }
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
///
/// The stages: the automatic start's candidates race their staged fits of the linear terms
/// ([`ShotFit::race`]); the winner continues to convergence ([`ShotFit::continue_winner`]); every
/// free term is fitted from there ([`ShotFit::final_stage`]), cells beyond the outlier threshold
/// are rejected one at a time ([`ShotFit::reject_outliers`]); the result is assessed
/// ([`assemble`]).
pub fn fit_shot(shot: &Shot, config: &FitConfig) -> Result<FitResult, FitError> {
    let t_start = Instant::now();
    let deadline = Some(t_start + std::time::Duration::from_secs_f64(config.settings.time_limit_s));
    let ctx = shot.flight_context();
    let start_error = |source| FitError::Start {
        shot: shot.path.display().to_string(),
        source,
    };
    let mut starts = start_points(shot, &ctx, config).map_err(start_error)?;
    // A body about a trim far from nose-first cannot be described by the linear default set
    // (its C_m has no zero away from 0°): without `[terms]` it gets the full-circle set.
    let full_circle;
    let replaced = starts[0].trim.is_some() && config.is_default_model();
    let config = match replaced {
        true => {
            full_circle = FitConfig {
                free: FitConfig::full_circle_terms(),
                ..config.clone()
            };
            starts = start_points(shot, &ctx, &full_circle).map_err(start_error)?;
            &full_circle
        }
        false => config,
    };
    // A spin the shot does not measure nor the configuration give, estimated by the start (the
    // yaw motion's arms, the twist), is fitted.
    let spin_freed;
    let config = match starts[0].spin.is_some() && !config.settings.fit_roll {
        true => {
            spin_freed = config.with_spin_fitted();
            &spin_freed
        }
        false => config,
    };
    check_counts(shot, config)?;
    let mach_ref = config
        .mach_ref
        .unwrap_or_else(|| (mean_mach(shot, &ctx, &starts[0]) * 100.0).round() / 100.0);
    let fit = ShotFit {
        shot: std::slice::from_ref(&shot),
        ctx: [ctx],
        config,
        mach_ref,
        deadline,
        gyroscopic: starts[0].gyroscopic,
        about_trim: starts[0].trim.is_some(),
    };
    let (candidates, best) = fit.race_spins(&starts);
    // The candidates are all single-arm or all tricyclic (start::GYROSCOPIC_PHASE_MIN_RAD).
    let winner_index = best.as_ref().map_or(0, |b| b.0);
    let (method, trim_flag) = start_method(&starts, replaced, winner_index);
    let start_info = |winner: usize| StartInfo {
        method: method.clone(),
        candidates: candidates.clone(),
        winner,
        spin: starts.get(winner).and_then(|s| s.spin.clone()),
    };
    let Some((winner, prob1, p1, mut log)) = best else {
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
    // Table knots no station reaches are held at their starts from here on (build::tables); the
    // stations' flow needs one more simulation, made only when there is a table.
    let flows = match config.tables.is_empty() {
        true => vec![],
        false => prob1.station_flows(0, &p1).unwrap_or_default(),
    };
    let unreached = tables::unreached_knots(config, &flows);
    let aero1 = prob1.aero(&p1);
    let held_config = tables::hold(config, &unreached, |k| match fit.about_trim {
        true => tables::value_of(&aero1, k),
        false => tables::knot_start(config, k, &aero1, fit.gyroscopic),
    });
    let fit = ShotFit {
        config: &held_config,
        ..fit
    };
    let config = &held_config;
    let (mut lay, mut run) = fit.final_stage(&prob1, &p1, &mut log);
    let mut rejected = vec![BTreeSet::new()];
    if config.settings.reject_outliers {
        fit.reject_outliers(&mut lay, &mut run, &mut rejected, &mut log);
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
    let mut result = assemble(config, &solution, &member);
    result
        .flags
        .extend(tables::not_identified_flag(&unreached, &flows));
    result.flags.extend(trim_flag);
    if let Some(t) = &starts[winner].trim {
        misfit_about_trim(&mut result, t);
    }
    Ok(result)
}

/// The start's method line of the result (naming the winner's estimated spin) and, for a start
/// about a trim, its flag (saying whether the full-circle default terms replaced the linear ones).
fn start_method(starts: &[StartPoint], replaced: bool, winner: usize) -> (String, Option<Flag>) {
    let method = if let Some(t) = &starts[0].trim {
        format!("measured α_t {:.1}–{:.1}° (mean beyond {TRIM_START_MIN_DEG}°): polynomial trajectory + scan of the oscillation of α_t about the measured trim over frequency and damping; every term from linear theory about the trim, 6-DoF fit from each candidate, lowest χ² wins", t.alpha_range_rad[0].to_degrees(), t.alpha_range_rad[1].to_degrees())
    } else if starts.iter().any(|sp| sp.gyroscopic) {
        let spin = starts
            .get(winner)
            .and_then(|s| s.spin.as_ref())
            .map(|s| format!(" ({})", s.text()))
            .unwrap_or_default();
        format!("polynomial trajectory + tricyclic (linear-theory) scan over the fast- and slow-arm frequencies{spin}; staged 6-DoF fit of the linear terms from each candidate, lowest χ² wins")
    } else {
        "polynomial trajectory + epicyclic (linear-theory) scan over pitch frequency; staged 6-DoF fit of the linear terms from each candidate, lowest χ² wins".to_string()
    };
    let trim_flag = starts[0].trim.as_ref().map(|t| Flag {
        kind: FlagKind::Trimmed,
        message: format!(
            "the body flies about a trim far from nose-first (measured α_t {:.1}–{:.1}°): the start was made about it{}; the stability block is linear theory about α_t = 0, the trims block about each trim",
            t.alpha_range_rad[0].to_degrees(),
            t.alpha_range_rad[1].to_degrees(),
            if replaced {
                format!(", and without [terms] the full-circle set {} is fitted", FitConfig::full_circle_terms().iter().map(|k| k.key()).collect::<Vec<_>>().join(", "))
            } else {
                String::new()
            }
        ),
    });
    (method, trim_flag)
}

/// The angle residual RMS, as a fraction of the measured oscillation's half range, beyond which
/// the fitted motion does not follow the measured oscillation at all (a wrong frequency or basin:
/// the start) rather than following it short of the noise (the model). A fit in the right basin
/// with a missing term misses by a small part of the motion (a fragment whose truth has `CA.c1`,
/// fitted without it: 0.20° RMS on a ±8.6° oscillation, 2 %, at χ²_ν = 16); one whose frequency or
/// phase is wrong misses by about the motion itself.
pub const MISFIT_START_FRACTION: f64 = 0.3;

/// A fit about a trim that converged far above the noise (χ²_ν beyond
/// [`crate::fit::core::solver::HOPELESS_REDUCED_CHI2`]) is not a result: its status becomes
/// [`FitStatus::Misfit`], and the `chi2` flag says whether the start or the model is the likelier
/// cause, from how much of the measured oscillation the residuals leave.
fn misfit_about_trim(result: &mut FitResult, t: &crate::fit::start::TrimStart) {
    if result.status != FitStatus::Converged
        || result.reduced_chi2 <= crate::fit::core::solver::HOPELESS_REDUCED_CHI2
    {
        return;
    }
    let rms = &result.residual_rms;
    let angle_rms = rms.pitch_deg.unwrap_or(0.0).max(rms.yaw_deg.unwrap_or(0.0));
    let half = 0.5 * (t.alpha_range_rad[1] - t.alpha_range_rad[0]).to_degrees();
    let why = if angle_rms >= MISFIT_START_FRACTION * half {
        format!(
            "the fitted motion does not follow the measured oscillation (angle residual RMS {angle_rms:.2}° against its ±{half:.1}°): the start is the likely cause (a wrong frequency or basin); try more candidates (settings.start_candidates) or give the rates in [initial]"
        )
    } else {
        format!(
            "the fitted motion follows the measured oscillation (angle residual RMS {angle_rms:.2}° against its ±{half:.1}°) but not to the noise: the model is the likely cause; free more of the moment about the trim (Cm.s3, or a C_m table around it), the axial force's variation (CA.c1), or Mach terms (Cm.s1m1)"
        )
    };
    result.status = FitStatus::Misfit;
    result.message = format!(
        "converged at χ²_ν = {:.2}, far above the noise: not a result; {why}",
        result.reduced_chi2
    );
    for f in result.flags.iter_mut().filter(|f| f.kind == FlagKind::Chi2) {
        f.message = format!("reduced χ² = {:.3}: {why}", result.reduced_chi2);
    }
    result.flags.push(Flag {
        kind: FlagKind::NotConverged,
        message: result.message.clone(),
    });
}

/// What the stages of one shot's fit share: the shot and its flight context (as the one-block
/// [`ProblemSpec`] takes them), the configuration, M_ref and the deadline.
struct ShotFit<'a> {
    shot: &'a [&'a Shot],
    ctx: [FlightContext; 1],
    config: &'a FitConfig,
    mach_ref: f64,
    deadline: Option<Instant>,
    /// Whether the start is tricyclic (a spinning body's: stage 1 also fits `Cnp.a1`, `Clp.a0`).
    gyroscopic: bool,
    /// Whether the start is about a trim (start::trim: stage 1 fits every term from its start).
    about_trim: bool,
}

/// The best start candidate of the race so far.
struct Best {
    /// Its index among the start points.
    index: usize,
    /// Its staged χ².
    chi2: f64,
    /// Where its staged fit ended.
    p: Vec<f64>,
    /// Its staged problem as built (without the race's step cap and cost counter).
    problem: FitProblem,
    /// Whether its staged fit converged.
    converged: bool,
    /// Integration steps its staged fit cost (the later candidates' budget).
    cost: Option<usize>,
    /// Its run, which opens the fit's log.
    log: FitLog,
}

/// Spins whose stage 1 ends within this factor of the best χ² go on to the final stage to be
/// compared ([`ShotFit::race_spins`]); an alias further off is not the answer (its stage 1 ends
/// 3× above the best on the twin shots).
const SPIN_STAGE1_KEEP: f64 = 1.5;
/// A spin whose raced (staged) χ² is beyond this factor of the best spin's is not continued:
/// the staged χ² of a few iterations ranks a cluster alias and the true spin within 1.5× of each
/// other either way round (seen: 4423 alias vs 5819 truth), but leaves the far ones beyond 4×.
const SPIN_RACE_KEEP: f64 = 4.0;
/// Stage-1 ends this close in χ² (relative) are the same minimum reached from two spins.
const SAME_MINIMUM_REL: f64 = 1e-6;

/// The end of stage 1: the winning candidate's index, its problem, point and log.
type Stage1 = (usize, FitProblem, Vec<f64>, FitLog);

/// The race of the start candidates: each one's line in the result, and the winner.
struct Race {
    candidates: Vec<StartCandidate>,
    best: Option<Best>,
}

impl ShotFit<'_> {
    fn spec(&self) -> ProblemSpec<'_> {
        ProblemSpec {
            shots: self.shot,
            ctxs: &self.ctx,
            config: self.config,
            mach_ref: self.mach_ref,
        }
    }

    /// Options of a final-stage solve: the configured iterations and tolerance, the deadline.
    fn final_options(&self) -> SolveOptions {
        SolveOptions::new(
            self.config.settings.max_iterations,
            self.config.settings.chi2_tolerance,
        )
        .until(self.deadline)
    }

    /// The race per spin: the candidates of each spin the start offers (one, or the aliases of
    /// a spin estimated from the arms, start::spin) race ([`ShotFit::race`]), each spin's winner
    /// is continued to the end of stage 1 ([`ShotFit::continue_winner`]) and the lowest χ² there
    /// wins. The staged χ² of a few iterations does not tell a cluster alias of the spin from the
    /// true one; stage 1 converged does (the alias stays several times above the noise). Each
    /// candidate's line in the result, and the winner (its index, stage-1 problem, point, log).
    fn race_spins(&self, starts: &[StartPoint]) -> (Vec<StartCandidate>, Option<Stage1>) {
        let spin_of = |i: usize| starts[i].spin.as_ref().map(|s| s.p_rad_s.to_bits());
        let mut groups: Vec<Vec<usize>> = vec![];
        for i in 0..starts.len() {
            match groups.iter_mut().find(|g| spin_of(g[0]) == spin_of(i)) {
                Some(g) => g.push(i),
                None => groups.push(vec![i]),
            }
        }
        let mut lines: Vec<Option<StartCandidate>> = vec![None; starts.len()];
        let mut winners: Vec<(usize, Best)> = vec![];
        for g in &groups {
            let sub: Vec<StartPoint> = g.iter().map(|&i| starts[i].clone()).collect();
            let race = self.race(&sub);
            for (j, c) in race.candidates.into_iter().enumerate() {
                lines[g[j]] = Some(c);
            }
            if let Some(b) = race.best {
                winners.push((g[b.index], b));
            }
        }
        let best_raced = winners
            .iter()
            .map(|w| w.1.chi2)
            .fold(f64::INFINITY, f64::min);
        let mut ends: Vec<(f64, Stage1)> = vec![];
        for (index, b) in winners {
            if b.chi2 > SPIN_RACE_KEEP * best_raced {
                continue;
            }
            let (problem, p, log) = self.continue_winner(b);
            let chi2 = log.last_chi2().unwrap_or(f64::INFINITY);
            ends.push((chi2, (index, problem, p, log)));
        }
        ends.sort_by(|a, b| a.0.total_cmp(&b.0));
        let best = ends.first().map_or(f64::INFINITY, |e| e.0);
        // Spins whose stage 1 ended within SPIN_STAGE1_KEEP of the best (and not at the same
        // point) are told apart by the final stage: stage 1 lacks the nonlinear terms, and a
        // cluster alias of the spin can end it a little lower than the true spin (seen: 543 vs
        // 555, where the final stage gives χ²_ν 1.39 to the alias and 1.0 to the truth).
        let mut close: Vec<(f64, Stage1)> = vec![];
        for e in ends {
            let same = close
                .iter()
                .any(|c| (c.0 - e.0).abs() <= SAME_MINIMUM_REL * e.0.abs());
            if e.0 <= SPIN_STAGE1_KEEP * best && !same {
                close.push(e);
            }
        }
        let pick = match close.len() {
            0 | 1 => 0,
            _ => {
                let finals: Vec<f64> = close
                    .iter()
                    .map(|(_, (_, prob, p, log))| {
                        let mut log = log.clone();
                        let (_, run) = self.final_stage(prob, p, &mut log);
                        run.history.last().map_or(f64::INFINITY, |h| h.chi2)
                    })
                    .collect();
                (0..finals.len())
                    .min_by(|&a, &b| finals[a].total_cmp(&finals[b]))
                    .unwrap_or(0)
            }
        };
        let chosen = (pick < close.len()).then(|| close.swap_remove(pick).1);
        (lines.into_iter().flatten().collect(), chosen)
    }

    /// Stage 1 from every candidate: the linear terms and the state, the rest held at zero. A
    /// candidate whose epicyclic fit is [`CANDIDATE_SCREEN`] times worse than the best is not
    /// tried; later candidates race the best so far ([`Abandon`]).
    fn race(&self, starts: &[StartPoint]) -> Race {
        let gyroscopic = starts[0].gyroscopic;
        // A start about a trim sets every term (start::trim): no linear stage to stage from.
        let about_trim = starts[0].trim.is_some();
        let (mut stage1_terms, later_terms): (Vec<TermKey>, Vec<TermKey>) = self
            .config
            .free
            .iter()
            .copied()
            .partition(|k| about_trim || is_stage1(k, gyroscopic));
        // A table's linear stand-in (build::tables); the table itself is held at 0 meanwhile.
        if !about_trim {
            stage1_terms.extend(tables::stand_ins(self.config, gyroscopic));
        }
        let mut race = Race {
            candidates: vec![],
            best: None,
        };
        // Integration steps of the best candidate's trajectory (the later candidates' step budget).
        let mut best_steps: Option<usize> = None;
        let best_ss = starts
            .iter()
            .map(|s| s.epicyclic_ss)
            .fold(f64::INFINITY, f64::min);
        for (ci, sp) in starts.iter().enumerate() {
            if ci > 0 && sp.epicyclic_ss > CANDIDATE_SCREEN * best_ss {
                race.candidates.push(StartCandidate {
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
            let (candidate, better) = self.run_candidate(
                (ci, sp),
                (&stage1_terms, &later_terms),
                race.best.as_ref(),
                &mut best_steps,
            );
            race.candidates.push(candidate);
            if let Some(b) = better {
                race.best = Some(b);
                best_steps = None;
            }
        }
        race
    }

    /// One candidate's staged fit, racing `best`: its line in the result, and itself when it is
    /// the new best.
    fn run_candidate(
        &self,
        (ci, sp): (usize, &StartPoint),
        (stage1_terms, later_terms): (&[TermKey], &[TermKey]),
        best: Option<&Best>,
        best_steps: &mut Option<usize>,
    ) -> (StartCandidate, Option<Best>) {
        let config = self.config;
        let free = free_states(self.shot[0], config);
        let mut state = sp.state;
        for (i, param) in StateParam::ALL.into_iter().enumerate() {
            if free[i] {
                if let Some(v) = config.initial.get(&param) {
                    state[i] = param.to_si(*v);
                }
            }
        }
        let mut lay = self.spec().build(&Stage {
            free_terms: stage1_terms,
            zero_terms: later_terms,
            aero_start: &|k| start_value(k, sp),
            states: &[state],
            rejected: &[BTreeSet::new()],
        });
        // The winner continues on its problem as built, without the race's counter and budgets.
        let unraced = lay.problem.clone();
        // A later candidate races the best so far, on a step budget set by the best trajectory.
        let racing = config.settings.race_starts;
        let race = best.filter(|_| racing).map(|b| Abandon {
            after_iterations: RACE_AFTER_ITERATIONS,
            best_chi2: b.chi2,
            ratio: RACE_RATIO,
            budget: config.settings.stage1_iterations,
            max_cost: b.cost.map(|c| CANDIDATE_COST_FACTOR * c.max(1)),
            far: b.cost.map(|c| (FAR_RATIO, FAR_COST_FACTOR * c.max(1))),
        });
        if racing {
            lay.problem.cost = Some(Default::default());
        }
        if let (None, Some(b), true) = (*best_steps, best, racing) {
            // Simulated once per new best, and only when a later candidate races it.
            *best_steps = b
                .problem
                .evaluate(&b.p)
                .ok()
                .map(|e| e.records.iter().map(|r| r.len()).sum::<usize>());
        }
        if let Some(steps) = *best_steps {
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
                .until(self.deadline)
                .raced(race),
            )
        };
        let chi2 = run.lin.as_ref().map(|l| l.chi2()).or_else(|| {
            lay.problem
                .residuals(&run.p)
                .ok()
                .map(|r| r.iter().map(|v| v * v).sum())
        });
        let label = candidate_label(sp, &run, race.as_ref(), chi2, &lay);
        let candidate = StartCandidate {
            label,
            wavelength_m: sp.wavelength_m,
            chi2_stage1: chi2,
            iterations: Some(run.iterations),
        };
        let better = chi2.filter(|&c| {
            run.outcome != LmOutcome::Abandoned
                && c.is_finite()
                && best.map(|b| c < b.chi2).unwrap_or(true)
        });
        let new_best = better.map(|c| {
            let mut log = FitLog::default();
            log.push(&run);
            Best {
                index: ci,
                chi2: c,
                cost: lay.problem.cost.as_ref().map(|_| lay.problem.cost_so_far()),
                converged: run.outcome == LmOutcome::Converged,
                p: run.p,
                problem: unraced,
                log,
            }
        });
        (candidate, new_best)
    }

    /// The winner continues its staged fit to convergence before the nonlinear terms are freed
    /// (unless its candidate run already converged: continuing would only re-linearise).
    fn continue_winner(&self, best: Best) -> (FitProblem, Vec<f64>, FitLog) {
        let Best {
            p,
            problem,
            mut log,
            converged,
            ..
        } = best;
        if converged {
            return (problem, p, log);
        }
        let run1 = solve(
            &problem,
            p,
            &SolveOptions::new(
                self.config.settings.max_iterations,
                self.config.settings.chi2_tolerance,
            )
            .relative(STAGE1_RELATIVE_TOLERANCE)
            .until(self.deadline),
        );
        log.push(&run1);
        (problem, run1.p, log)
    }

    /// Stage 2: every free term, from the stage-1 point.
    fn final_stage(&self, prob1: &FitProblem, p1: &[f64], log: &mut FitLog) -> (Built, LmRun) {
        let state1 = prob1.state_params(0, p1);
        let aero1 = prob1.aero(p1);
        let aero_start = |k: &TermKey| match k.knot {
            None => aero1.form_term_value(k.coefficient, k.alpha_form, k.alpha_power, k.mach_power),
            Some(_) if self.about_trim => tables::value_of(&aero1, k),
            Some(_) => tables::knot_start(self.config, k, &aero1, self.gyroscopic),
        };
        let lay = self.spec().build(&Stage {
            free_terms: &self.config.free,
            zero_terms: &[],
            aero_start: &aero_start,
            states: &[state1],
            rejected: &[BTreeSet::new()],
        });
        let run = solve(&lay.problem, lay.p0.clone(), &self.final_options());
        log.push(&run);
        (lay, run)
    }

    /// Outlier rejection: drop the worst cell beyond the threshold and refit, while allowed.
    fn reject_outliers(
        &self,
        lay: &mut Built,
        run: &mut LmRun,
        rejected: &mut [BTreeSet<(usize, Channel)>],
        log: &mut FitLog,
    ) {
        let settings = &self.config.settings;
        let n_cells = cells_of(self.shot[0], &BTreeSet::new()).len();
        let max_rej = (settings.max_rejected_fraction * n_cells as f64).floor() as usize;
        while rejected[0].len() < max_rej {
            let Some(lin) = run.lin.as_ref() else { break };
            let (mut worst, mut wi) = (0.0, None);
            let dof = lin.r.len().saturating_sub(lay.problem.n_params()).max(1);
            let thr = outlier_threshold(settings.outlier_sigma, lin.chi2() / dof as f64);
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
            let a_start = |k: &TermKey| tables::value_of(&am, k);
            *lay = self.spec().build(&Stage {
                free_terms: &self.config.free,
                zero_terms: &[],
                aero_start: &a_start,
                states: &[st],
                rejected,
            });
            *run = solve(&lay.problem, lay.p0.clone(), &self.final_options());
            log.push(run);
        }
    }
}

/// A candidate's line in the result: its start point's label, and why it stopped when the race
/// abandoned it or its start could not be simulated.
fn candidate_label(
    sp: &StartPoint,
    run: &LmRun,
    race: Option<&Abandon>,
    chi2: Option<f64>,
    lay: &Built,
) -> String {
    match (run.outcome, race) {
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
    }
}
