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
pub mod start;

use crate::fit::assess::{assemble_member, FitLog, Member, Solution, Solved};
use crate::fit::build::{ProblemSpec, Stage};
use crate::fit::config::{FitConfig, StateParam, TermKey};
use crate::fit::core::solver::{solve, SolveOptions};
use crate::fit::result::group::GroupFitResult;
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

/// A start of the joint fit: its name, the shared terms (in the order of the free terms) and the
/// members' states (SI).
type StartCandidate = (&'static str, Vec<f64>, Vec<[f64; 12]>);

/// Whether a fit result holds a value of every initial-state parameter.
fn has_every_state(fit: &FitResult) -> bool {
    StateParam::ALL
        .iter()
        .all(|p| fit.initial_state.get(p.name()).is_some())
}

/// Fit `shots` together. `singles` are their single-shot fits (same order) used as starts; any that
/// is missing (or lacks an initial-state value) is computed. Shots need not share a facility or
/// atmosphere.
pub fn fit_group(
    name: &str,
    shots: &[&Shot],
    config: &FitConfig,
    singles: &[Option<FitResult>],
) -> Result<GroupFitResult, FitError> {
    let t0 = Instant::now();
    let mut starts = Vec::with_capacity(shots.len());
    for (i, shot) in shots.iter().enumerate() {
        // A single fit is a start only with every initial-state value: one that lacks any (a
        // result from elsewhere) is not zero-filled; the shot is fitted alone first instead.
        match singles.get(i).and_then(|s| s.clone()) {
            Some(s) if has_every_state(&s) => starts.push(s),
            _ => starts.push(fit_shot(shot, config)?),
        }
    }
    let ctxs: Vec<FlightContext> = shots
        .iter()
        .map(|s| FlightContext::new(&s.body, &s.atmosphere, s.facility.gravity_m_s2))
        .collect();
    let mach_ref = config.mach_ref.unwrap_or_else(|| {
        let m: f64 = starts
            .iter()
            .map(|s| 0.5 * (s.mach_range[0] + s.mach_range[1]))
            .sum::<f64>()
            / starts.len().max(1) as f64;
        (m * 100.0).round() / 100.0
    });
    // Shared start: inverse-variance mean of the single estimates (converged ones with a σ).
    let aero_start = |k: &TermKey| -> f64 {
        let (mut sw, mut swx, mut any) = (0.0, 0.0, None);
        for s in &starts {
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
    };
    let state_start: Vec<[f64; 12]> = starts
        .iter()
        .map(|s| {
            let mut v = [0.0; 12];
            for (i, p) in StateParam::ALL.into_iter().enumerate() {
                // Present by the check above (and fit_shot writes every value).
                if let Some(x) = s.initial_state.get(p.name()) {
                    v[i] = p.to_si(x);
                }
            }
            v
        })
        .collect();
    let rejected: Vec<BTreeSet<_>> = vec![BTreeSet::new(); shots.len()];
    // The shared terms held at a start, the members' states at theirs: the problem of stage 1
    // below, and the χ² by which the starts are compared.
    let held_at = |terms: &dyn Fn(&TermKey) -> f64, states: &[[f64; 12]]| {
        let mut held = ProblemSpec {
            shots,
            ctxs: &ctxs,
            config,
            mach_ref,
        }
        .build(&Stage {
            free_terms: &[],
            zero_terms: &[],
            aero_start: terms,
            states,
            rejected: &rejected,
        });
        held.problem
            .aero_terms
            .extend(config.free.iter().map(|k| (*k, None, terms(k))));
        let chi2 = held
            .problem
            .residuals(&held.p0)
            .map(|r| r.iter().map(|v| v * v).sum::<f64>())
            .unwrap_or(f64::INFINITY);
        (held, chi2)
    };
    // Start candidates: the inverse-variance mean with the single-fit states, and the
    // information-weighted mean with the states conditioned on it (module `group_start`), with
    // and without that shift. The smallest χ² wins; ties keep the first.
    let info = crate::fit::group::start::information_start(&starts, &config.free, mach_ref);
    let consistency = info.as_ref().map(|i| i.consistency);
    let mut candidates: Vec<StartCandidate> = vec![(
        "inverse-variance mean",
        config.free.iter().map(&aero_start).collect(),
        state_start.clone(),
    )];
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
        candidates.push((
            "information-weighted mean, states conditioned on it",
            info.terms.clone(),
            conditioned,
        ));
        candidates.push(("information-weighted mean", info.terms, state_start.clone()));
    }
    let term_fn = |values: &[f64]| {
        let values = values.to_vec();
        move |k: &TermKey| match config.free.iter().position(|f| f == k) {
            Some(i) => values[i],
            None => aero_start(k),
        }
    };
    let (first_held, first_chi2) = held_at(&term_fn(&candidates[0].1), &candidates[0].2);
    let (mut chosen, mut held, mut start_chi2) = (0, first_held, first_chi2);
    for (c, (_, terms, states)) in candidates.iter().enumerate().skip(1) {
        let (h, chi2) = held_at(&term_fn(terms), states);
        if chi2 < start_chi2 {
            (chosen, held, start_chi2) = (c, h, chi2);
        }
    }
    let (start_name, start_terms, state_start) = candidates.swap_remove(chosen);
    let aero_start = term_fn(&start_terms);
    // Stage 1: each member's state alone under the shared start (the shared terms held). Members
    // whose single fits disagree with the shared model (a Mach trend the model lacks, say) must
    // first re-phase their own motion; with everything free at once that is a long crawl along a
    // curved valley, while with the terms held the problem splits into small independent ones.
    // Only when the shared start does not describe the members: its χ² beyond
    // GROUP_STAGE_RATIO × their single fits' (a consistent group starts near its minimum, and
    // the stage would only cost iterations).
    let single_chi2: f64 = starts.iter().map(|s| s.chi2).sum();
    let state_start: Vec<[f64; 12]> = if start_chi2 > GROUP_STAGE_RATIO * single_chi2 {
        let staged = solve(
            &held.problem,
            held.p0.clone(),
            &SolveOptions::new(
                config.settings.max_iterations,
                config.settings.chi2_tolerance,
            ),
        );
        if staged.lin.is_some() {
            (0..shots.len())
                .map(|b| held.problem.state_params(b, &staged.p))
                .collect()
        } else {
            state_start
        }
    } else {
        state_start
    };
    let lay = ProblemSpec {
        shots,
        ctxs: &ctxs,
        config,
        mach_ref,
    }
    .build(&Stage {
        free_terms: &config.free,
        zero_terms: &[],
        aero_start: &aero_start,
        states: &state_start,
        rejected: &rejected,
    });
    let run = solve(
        &lay.problem,
        lay.p0.clone(),
        &SolveOptions::new(
            config.settings.max_iterations,
            config.settings.chi2_tolerance,
        ),
    );
    let start = StartInfo {
        method: format!(
            "multiple fit of {} shots started from their single fits (shared terms: {start_name})",
            shots.len()
        ),
        candidates: vec![],
        winner: 0,
    };
    // One exact linearisation and one (Schur) covariance for all members.
    let solved = Solved::new(&lay.problem, &run.p);
    let mut log = FitLog::default();
    log.push(&run);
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
                rejected: &rejected[b],
                block: b,
            };
            assemble_member(config, &solution, &member, solved.as_ref())
        })
        .collect();
    let first = members.first().cloned();
    let Some(first) = first else {
        return Err(FitError::TooFewMeasurements {
            shot: name.into(),
            residuals: 0,
            params: 0,
            terms: 0,
            states: 0,
        });
    };
    // Shared-term correlation from the group covariance.
    let mut correlation = Correlation::default();
    let mut flags = vec![];
    if let Some(solved) = &solved {
        let k = config.free.len();
        let cov = solved.leading(k, first.reduced_chi2.max(f64::MIN_POSITIVE));
        let full = cov.correlation();
        correlation.names = (0..k).map(|i| lay.problem.params[i].name.clone()).collect();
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
    for m in &members {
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
        &starts, &first,
    ));
    if !matches!(first.status, FitStatus::Converged) {
        // Members that disagree beyond their σ's give the joint problem many poor local minima
        // (e.g. one pitch frequency for shots whose frequencies differ): say so, it is the cause.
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
        elapsed_s: t0.elapsed().as_secs_f64(),
    })
}
