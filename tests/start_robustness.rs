//! Robustness of the automatic start: 40 seeded synthetic shots with random initial angles and
//! rates, spread over the three facilities, each fitted from scratch. A fit "reached the global
//! minimum" when it converged and its χ² is no worse (to 1e-3 relative) than the χ² of a second fit
//! of the same shot started at the true initial state (the `[initial]` table of the config, which
//! gives the starts of free state parameters and the values of held ones). The truth start is not a
//! proof of the global minimum, but a start-independent reference: an automatic fit that lands in a
//! different, worse minimum fails. Acceptance (the fit issue's): ≥ 95 % of the shots (38 of 40).
//!
//! Shots: shot `k` (0…39) is fired in facility `k mod 3` with the body of that facility's example
//! spec (`arf-207m`: the capsule EX-CAP-01; `spark-200m`: the finner EX-FIN-01, roll measured;
//! `hffaf-23m`: the small cone EX-HFF-01), noise seed `k`, and an initial pitch and yaw of random
//! sign and magnitude uniform in 2…8° and body rates q, r uniform within ± a rate of the order
//! (pitch frequency × amplitude) of the body: 30 rad/s (capsule, ω ≈ 240 rad/s), 10 rad/s (finner,
//! ω ≈ 110 rad/s), 200 rad/s (HFF cone, ω ≈ 1300 rad/s). The free terms are the true ones.
//!
//! Runs in ~15 s in release on 2 cores (80 fits); in the dev profile (opt-level 1) a few times
//! longer. `--nocapture` prints the per-shot table.

mod common;
use common::corpus::{robustness_config, robustness_spec};

use rangefit::fit::{fit_shot, FitResult, FitStatus};
use rangefit::input::load_shot;
use rangefit::physics::aero::exponent_key;
use rangefit::physics::FlightContext;
use rangefit::simulate::spec::{aero_from_file, InitialStateFile};
use rangefit::simulate::synth::{resolve_facility, simulate_shot, SimulationSpec};
use rangefit::simulate::write::write_shot;
use rangefit::simulate::{propagate, IntegratorSettings};
use rayon::prelude::*;
use std::fmt::Write as _;

/// Number of shots.
const N_SHOTS: u64 = 40;
/// Shots that must reach the global minimum (95 %).
const MIN_REACHED: usize = 38;
/// The automatic fit's χ² may exceed the truth-started fit's by this fraction (solver tolerance:
/// the two stop at slightly different points of the same minimum).
const CHI2_REL_TOL: f64 = 1e-3;
/// The outcome of one shot.
struct ShotOutcome {
    k: u64,
    facility: String,
    pitch_deg: f64,
    yaw_deg: f64,
    q_rad_s: f64,
    r_rad_s: f64,
    auto_status: Option<FitStatus>,
    auto_chi2: f64,
    auto_chi2_nu: f64,
    truth_chi2: f64,
    /// Largest |estimate − true|/σ over the aero terms of the automatic fit, and its term.
    max_z: (f64, String),
    winner: String,
    time_s: f64,
    reached: bool,
    note: String,
}

fn max_z(fit: &FitResult, spec: &SimulationSpec) -> (f64, String) {
    let mut worst = (0.0, String::new());
    for (coef, list) in &spec.aero {
        for [v, a, m] in list {
            let key = format!("{coef}.{}", exponent_key(*a as u32, *m as u32));
            match fit.term(&key).and_then(|e| Some((e.value, e.sigma?))) {
                Some((e, s)) if ((e - v) / s).abs() > worst.0 => worst = (((e - v) / s).abs(), key),
                Some(_) => {}
                None => return (f64::INFINITY, key),
            }
        }
    }
    worst
}

fn run_shot(k: u64) -> ShotOutcome {
    let spec = robustness_spec(k);
    let facility = resolve_facility(&spec).unwrap();
    let synthetic = simulate_shot(&spec, &facility).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let written = write_shot(&synthetic, &spec, &facility, dir.path()).unwrap();
    let shot = load_shot(&written.shot).unwrap();

    // The true state at the fit's epoch (the first station time), from the shot's own context.
    let ctx = FlightContext::new(&shot.body, &shot.atmosphere, shot.facility.gravity_m_s2);
    let aero = aero_from_file(&spec.aero, spec.mach_ref).unwrap();
    let t_first = shot.observations[0].t_s;
    let prop = propagate(
        &ctx,
        &aero,
        spec.initial.t_s,
        spec.initial.state_vector(),
        &[t_first],
        IntegratorSettings::default(),
    )
    .unwrap();
    let truth_state = InitialStateFile::from_state(t_first, &prop.states[0]);

    let t0 = std::time::Instant::now();
    let auto = fit_shot(&shot, &robustness_config(&spec, None));
    let truth = fit_shot(&shot, &robustness_config(&spec, Some(&truth_state)));
    let time_s = t0.elapsed().as_secs_f64();

    let mut out = ShotOutcome {
        k,
        facility: facility.name.clone(),
        pitch_deg: spec.initial.pitch_deg,
        yaw_deg: spec.initial.yaw_deg,
        q_rad_s: spec.initial.q_rad_s,
        r_rad_s: spec.initial.r_rad_s,
        auto_status: None,
        auto_chi2: f64::NAN,
        auto_chi2_nu: f64::NAN,
        truth_chi2: f64::NAN,
        max_z: (f64::NAN, String::new()),
        winner: String::new(),
        time_s,
        reached: false,
        note: String::new(),
    };
    match &truth {
        Ok(t) if t.status == FitStatus::Converged => out.truth_chi2 = t.chi2,
        Ok(t) => out.note = format!("truth start {:?}: {}", t.status, t.message),
        Err(e) => out.note = format!("truth start: {e}"),
    }
    match auto {
        Ok(a) => {
            out.auto_status = Some(a.status);
            out.auto_chi2 = a.chi2;
            out.auto_chi2_nu = a.reduced_chi2;
            out.max_z = max_z(&a, &spec);
            out.winner = a
                .start
                .candidates
                .get(a.start.winner)
                .map(|c| {
                    format!(
                        "{}/{}: {}",
                        a.start.winner + 1,
                        a.start.candidates.len(),
                        c.label
                    )
                })
                .unwrap_or_default();
            // Without a converged truth-started reference, the automatic fit's own χ² decides.
            let reference = if out.truth_chi2.is_finite() {
                out.truth_chi2
            } else {
                f64::INFINITY
            };
            out.reached =
                a.status == FitStatus::Converged && a.chi2 <= reference * (1.0 + CHI2_REL_TOL);
            if a.status != FitStatus::Converged {
                out.note = format!("{:?}: {} {}", a.status, a.message, out.note);
            }
        }
        Err(e) => out.note = format!("automatic: {e} {}", out.note),
    }
    out
}

#[test]
fn automatic_start_reaches_global_minimum() {
    let t0 = std::time::Instant::now();
    let outcomes: Vec<ShotOutcome> = (0..N_SHOTS).into_par_iter().map(run_shot).collect();
    let wall = t0.elapsed().as_secs_f64();

    let mut table = String::new();
    writeln!(
        table,
        "shot  facility    pitch0  yaw0    q0       r0       status       chi2_nu  chi2_auto   chi2_truth  max|z| (term)     time_s  result  start winner"
    )
    .unwrap();
    for o in &outcomes {
        writeln!(
            table,
            "{:>4}  {:<10} {:>+6.2} {:>+6.2} {:>+8.2} {:>+8.2}  {:<11} {:>7.3} {:>11.3} {:>11.3} {:>6.2} {:<10} {:>6.2}  {:<6}  {} {}",
            o.k,
            o.facility,
            o.pitch_deg,
            o.yaw_deg,
            o.q_rad_s,
            o.r_rad_s,
            o.auto_status.map_or("error".into(), |s| format!("{s:?}")),
            o.auto_chi2_nu,
            o.auto_chi2,
            o.truth_chi2,
            o.max_z.0,
            o.max_z.1,
            o.time_s,
            if o.reached { "ok" } else { "MISS" },
            o.winner,
            o.note
        )
        .unwrap();
    }
    let reached = outcomes.iter().filter(|o| o.reached).count();
    let mean_time = outcomes.iter().map(|o| o.time_s).sum::<f64>() / outcomes.len() as f64;
    writeln!(
        table,
        "reached the global minimum: {reached}/{N_SHOTS} (need {MIN_REACHED}); \
         mean time per shot (two fits) {mean_time:.2} s, wall {wall:.1} s"
    )
    .unwrap();
    for fac in ["arf-207m", "spark-200m", "hffaf-23m"] {
        let of: Vec<&ShotOutcome> = outcomes.iter().filter(|o| o.facility == fac).collect();
        writeln!(
            table,
            "  {fac}: {}/{}",
            of.iter().filter(|o| o.reached).count(),
            of.len()
        )
        .unwrap();
    }
    print!("{table}");
    assert!(
        reached >= MIN_REACHED,
        "only {reached}/{N_SHOTS} shots reached the global minimum:\n{table}"
    );
}
