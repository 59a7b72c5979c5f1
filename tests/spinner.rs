//! Spin-stabilised projectiles: roll unwrapping (closed form), one quick spinner fit with roll
//! measured (default suite), and the long twin experiment and start-robustness runs (ignored).
//!
//! The body is a generic 30 mm shell (not the reference REF-SHL-01's 20 mm): 0.35 kg,
//! `I_xx = 0.1225 m D²`, `I_yy = 0.735 m D²`, `C_A = 0.30 + 2.5 α_t²`, `C_Nα = 2.8`,
//! `C_mqs = −10`, `C_npα = 0.3`, `C_lp = −0.015`, with `C_mα = +2.0` (statically unstable,
//! held by spin: the spin is set from the wanted gyroscopic stability factor, `P = √(4 M S_g)`,
//! `p = P I_yy V/I_xx`) or `C_mα = −1.5` (statically stable, spun at a twist of 20 calibres).
//! Stations: the clustered `ranges/arf-207m.toml` (10 clusters of 5, 1.5 m apart) or the uniform
//! `tests/data/spin-uniform-120m.toml` (60 stations every 2 m). Free terms: `CA a0 a2, CN a1,
//! Cm a1, Cmqs a0, Cnp a1`, plus `Clp a0` and the spin when roll is measured; without roll data
//! `C_lp` is held at its truth and the spin at the true initial spin (`[initial] p_rad_s`).
//!
//! Long runs: `cargo test --release --test spinner -- --ignored --nocapture`.

mod common;
use common::spinner::*;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rangefit::fit::start::unwrap_roll;
use rangefit::fit::{fit_shot, FitResult, FitStatus};
use rangefit::input::load_shot;
use rangefit::simulate::spec::{aero_from_file, InitialStateFile};
use rangefit::simulate::synth::{resolve_facility, simulate_shot, SimulationSpec};
use rangefit::simulate::write::write_shot;
use rangefit::simulate::{propagate, IntegratorSettings};
use rayon::prelude::*;
use std::fmt::Write as _;

/// Simulate, write, read back and fit; optionally also fit from the true state at the first
/// station. Without roll the spin is held at the spec's launch spin, or (`spin_at_first_station`)
/// at the true spin at the first station.
fn simulate_and_fit_with(
    spec: &SimulationSpec,
    roll: bool,
    with_truth_start: bool,
    spin_at_first_station: bool,
) -> (Result<FitResult, String>, Option<Result<FitResult, String>>) {
    let facility = resolve_facility(spec).unwrap();
    let synthetic = simulate_shot(spec, &facility).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let written = write_shot(&synthetic, spec, &facility, dir.path()).unwrap();
    let shot = load_shot(&written.shot).unwrap();
    let ctx = shot.flight_context();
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
    let mut st = InitialStateFile::from_state(t_first, &prop.states[0]);
    let mut held = spec.clone();
    if spin_at_first_station {
        held.initial.p_rad_s = st.p_rad_s;
    }
    let auto = fit_shot(&shot, &config_for(&held, roll, None)).map_err(|e| e.to_string());
    let truth = with_truth_start.then(|| {
        if !roll {
            // Without roll data the spin is held, not fitted: both fits must hold the same value
            // (the configured one), so that they differ only in their start.
            st.p_rad_s = held.initial.p_rad_s;
        }
        fit_shot(&shot, &config_for(spec, roll, Some(&st))).map_err(|e| e.to_string())
    });
    (auto, truth)
}

/// [`simulate_and_fit_with`] holding the launch spin.
fn simulate_and_fit(
    spec: &SimulationSpec,
    roll: bool,
    with_truth_start: bool,
) -> (Result<FitResult, String>, Option<Result<FitResult, String>>) {
    simulate_and_fit_with(spec, roll, with_truth_start, false)
}

/// Roll unwrapping, closed form: 8000 rad/s (≈ 2.5 turns between clustered stations 1.5 m apart
/// at 850 m/s, ≈ 36 turns across a 21.5 m cluster gap), decaying at 1 %/0.1 s, measured mod 2π
/// without noise; the start's hint is 5 % off. The recovered rate must be within
/// [`ROLL_RATE_TOL`] of the truth at the first station.
#[test]
fn roll_unwrapped_over_many_turns() {
    /// Tolerance: the quadratic fits an exponential decay `e^{−kt}` (kt ≤ 0.03): the neglected
    /// cubic term changes the fitted initial rate by ~1e-5 relative.
    const ROLL_RATE_TOL: f64 = 1e-3;
    let p0 = 8000.0;
    let k = 0.1;
    let v = 850.0;
    let mut meas = vec![];
    for c in 0..10 {
        for j in 0..5 {
            let x = 5.0 + 23.5 * c as f64 + 1.5 * j as f64;
            let t = x / v;
            let phi = p0 / k * (1.0 - (-k * t).exp());
            let w = (phi + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI)
                - std::f64::consts::PI;
            meas.push((t - 5.0 / v, w));
        }
    }
    let fit = unwrap_roll(&meas, Some(1.05 * p0)).unwrap();
    let q = fit.quadratic.unwrap();
    let p_first = p0 * (-k * 5.0 / v).exp();
    println!("rate {:.3} (true {p_first:.3}), ṗ {:.2}", q[1], q[2]);
    assert!(((q[1] - p_first) / p_first).abs() < ROLL_RATE_TOL, "{q:?}");
    // Without a hint: the closest pair sets the first estimate (here 2.5 turns apart, so the
    // wrapped difference cannot give it) — the unwrapping must then rely on the hint: a rate
    // from the closest pair is only right when that pair is less than half a turn apart.
    let slow: Vec<(f64, f64)> = meas
        .iter()
        .map(|&(t, _)| {
            let phi: f64 = 200.0 * t;
            (
                t,
                (phi + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI)
                    - std::f64::consts::PI,
            )
        })
        .collect();
    let fit = unwrap_roll(&slow, None).unwrap();
    assert!(
        (fit.rate_rad_s - 200.0).abs() < ROLL_RATE_TOL * 200.0,
        "{fit:?}"
    );
}

/// Largest |z| of a quick spinner fit from scratch (default suite).
const QUICK_Z_MAX: f64 = 4.0;

/// One 30 mm shell, statically unstable (S_g 2.5), clustered stations, roll measured (spin and
/// C_lp fitted): converges from the automatic start with every free term within 4σ.
#[test]
fn spinner_with_roll_fits_from_scratch() {
    let f = Flight {
        cma: 2.0,
        sg: 2.5,
        speed_m_s: 850.0,
        clustered: true,
        roll: true,
        pitch_deg: 1.5,
        yaw_deg: -1.0,
        q_rad_s: 20.0,
        r_rad_s: -15.0,
        scale: 1.0,
    };
    let spec = spec_for(&f, "SPIN-QUICK", 11);
    let (fit, _) = simulate_and_fit(&spec, true, false);
    let fit = fit.unwrap();
    println!(
        "{:?} {} iterations χ²_ν {:.3} {:.3} s start {}",
        fit.status,
        fit.iterations,
        fit.reduced_chi2,
        fit.elapsed_s,
        fit.candidates_summary().join(" | ")
    );
    assert_eq!(fit.status, FitStatus::Converged, "{}", fit.message);
    for (key, v) in true_terms(&spec) {
        let e = fit.term(&key).unwrap();
        let z = (e.value - v) / e.sigma.unwrap();
        println!(
            "  {key:8} true {v:9.4} fit {:9.4} ± {:.4} z {z:+.2}",
            e.value,
            e.sigma.unwrap()
        );
        assert!(z.abs() < QUICK_Z_MAX, "{key}: z = {z:.2}");
    }
    assert!(fit.stability.as_ref().is_some_and(|s| s.spinning));
}

/// One twin seed: seed, flight, fit (or error), true terms.
type TwinRow = (u64, Flight, Result<FitResult, String>, Vec<(String, f64)>);

/// Twin-experiment acceptance (issue 9): pooled `|z| ≤ 1` in 60–76 %, `|z| ≤ 2` ≥ 92 %.
const COVER1_BAND: (f64, f64) = (0.60, 0.76);
const COVER2_POOLED_MIN: f64 = 0.92;

#[test]
#[ignore = "long: cargo test --release --test spinner -- --ignored --nocapture"]
fn twin_spinner_coverage() {
    let n: u64 = std::env::var("RANGEFIT_TWIN_SEEDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(64);
    let t0 = std::time::Instant::now();
    // RANGEFIT_TWIN_ONLY=k runs seed k alone (to look at one case).
    let only: Option<u64> = std::env::var("RANGEFIT_TWIN_ONLY")
        .ok()
        .and_then(|s| s.parse().ok());
    let seeds: Vec<u64> = match only {
        Some(k) => vec![k],
        None => (1..=n).collect(),
    };
    let rows: Vec<TwinRow> = seeds
        .into_par_iter()
        .map(|k| {
            let f = twin_flight(k);
            let spec = spec_for(&f, &format!("SPIN-TWIN-{k:03}"), 1000 + k);
            let (fit, _) = simulate_and_fit(&spec, f.roll, false);
            if only.is_some() {
                if let Ok(fit) = &fit {
                    println!("{}", rangefit::fit::result::summary::summary_text(fit));
                    println!("{}", fit.candidates_summary().join("\n"));
                    for h in &fit.history {
                        print!("{:.1} ", h.chi2);
                    }
                    println!();
                }
            }
            (k, f, fit, true_terms(&spec))
        })
        .collect();
    let wall = t0.elapsed().as_secs_f64();
    let mut out = String::new();
    let keys: Vec<String> = true_terms(&spec_for(&twin_flight(0), "x", 0))
        .into_iter()
        .map(|t| t.0)
        .collect();
    writeln!(out, "seed  Cm    S_g   V    stations  roll  status       chi2_nu  time_s  S_g fit  z per term ({})", keys.join(", ")).unwrap();
    let mut per_term: Vec<Vec<f64>> = vec![vec![]; keys.len()];
    let mut times = vec![];
    for (k, f, fit, truth) in &rows {
        let mut zs = vec![];
        let (status, chi2, time, sg) = match fit {
            Ok(fit) => {
                times.push(fit.elapsed_s);
                for (j, key) in keys.iter().enumerate() {
                    let tv = truth.iter().find(|t| &t.0 == key).map(|t| t.1).unwrap();
                    let z = match (fit.status, fit.term(key)) {
                        (_, Some(e)) if e.fixed => continue,
                        (FitStatus::Converged, Some(e)) => {
                            e.sigma.map_or(f64::INFINITY, |s| (e.value - tv) / s)
                        }
                        _ => f64::INFINITY,
                    };
                    per_term[j].push(z);
                    zs.push(format!("{key}:{z:+.2}"));
                }
                (
                    format!("{:?}", fit.status),
                    fit.reduced_chi2,
                    fit.elapsed_s,
                    fit.stability
                        .as_ref()
                        .and_then(|s| s.gyroscopic_sg)
                        .map_or(f64::NAN, |v| v.value),
                )
            }
            Err(e) => {
                for z in per_term.iter_mut() {
                    z.push(f64::INFINITY);
                }
                (format!("error {e}"), f64::NAN, f64::NAN, f64::NAN)
            }
        };
        writeln!(
            out,
            "{k:>4}  {:+.1}  {:>4.1}  {:>4.0} {:<9} {:<5} {status:<12} {chi2:>7.3} {time:>7.3}  {sg:>7.3}  {}",
            f.cma,
            f.sg,
            f.speed_m_s,
            if f.clustered { "clustered" } else { "uniform" },
            f.roll,
            zs.join(" ")
        )
        .unwrap();
    }
    let mut pooled = vec![];
    writeln!(out, "\nterm      n   mean z  std z  cover1  cover2").unwrap();
    for (j, key) in keys.iter().enumerate() {
        let z = &per_term[j];
        if z.is_empty() {
            continue;
        }
        pooled.extend(z.iter().copied());
        let fin: Vec<f64> = z.iter().copied().filter(|v| v.is_finite()).collect();
        let m = fin.iter().sum::<f64>() / fin.len().max(1) as f64;
        let sd = (fin.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (fin.len().max(2) - 1) as f64)
            .sqrt();
        let c = |t: f64| z.iter().filter(|v| v.abs() <= t).count() as f64 / z.len() as f64;
        writeln!(
            out,
            "{key:<8} {:>3}  {m:+.2}   {sd:.2}   {:>4.0}%   {:>4.0}%",
            z.len(),
            100.0 * c(1.0),
            100.0 * c(2.0)
        )
        .unwrap();
    }
    let c1 = pooled.iter().filter(|v| v.abs() <= 1.0).count() as f64 / pooled.len() as f64;
    let c2 = pooled.iter().filter(|v| v.abs() <= 2.0).count() as f64 / pooled.len() as f64;
    let failed = rows
        .iter()
        .filter(|r| !matches!(&r.2, Ok(f) if f.status == FitStatus::Converged))
        .count();
    let mean_t = times.iter().sum::<f64>() / times.len().max(1) as f64;
    writeln!(
        out,
        "pooled: |z| ≤ 1 {:.1} % (target 60–76 %), |z| ≤ 2 {:.1} % (target ≥ 92 %); not converged {failed}/{n}; mean fit {mean_t:.2} s, wall {wall:.1} s",
        100.0 * c1,
        100.0 * c2
    )
    .unwrap();
    print!("{out}");
    assert!(
        (COVER1_BAND.0..=COVER1_BAND.1).contains(&c1) && c2 >= COVER2_POOLED_MIN,
        "coverage |z|≤1 {c1:.3}, |z|≤2 {c2:.3}"
    );
}

/// Start robustness (issue 9): 40 random spinner shots, S_g uniform in 1.3–5, initial pitch and
/// yaw of random sign and magnitude 0.5–5°, rates q, r within ± the fast arm's turning rate ×
/// speed × 2°, launch speed 600–900 m/s, stations alternately clustered and uniform, roll measured
/// on every third shot. Reached when the automatic fit converged with a χ² no worse (1e-3
/// relative) than the fit started at the true state (free parameters at their true values at the
/// first station; a held spin at the same configured value as the automatic fit's). Acceptance
/// ≥ 95 % (38 of 40).
#[test]
#[ignore = "long: cargo test --release --test spinner -- --ignored --nocapture"]
fn spinner_start_robustness() {
    const N: u64 = 40;
    const MIN_REACHED: usize = 38;
    const CHI2_REL_TOL: f64 = 1e-3;
    let t0 = std::time::Instant::now();
    let rows: Vec<(u64, Flight, String, bool)> = (0..N)
        .into_par_iter()
        .map(|k| {
            let mut rng = ChaCha8Rng::seed_from_u64(9_000 + k);
            let ang = |rng: &mut ChaCha8Rng| {
                let s = if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
                s * rng.gen_range(0.5..5.0)
            };
            let pitch = ang(&mut rng);
            let yaw = ang(&mut rng);
            let sg = rng.gen_range(1.3..5.0);
            let v = rng.gen_range(600.0..900.0);
            let mut f = Flight {
                cma: 2.0,
                sg,
                speed_m_s: v,
                clustered: k % 2 == 0,
                roll: k % 3 == 0,
                pitch_deg: pitch,
                yaw_deg: yaw,
                q_rad_s: 0.0,
                r_rad_s: 0.0,
                scale: 1.0,
            };
            let (_, _, ixx, iyy) = body(&f);
            let p_m = ixx * spin_rad_s(&f) / (iyy * v);
            let rate_max = p_m * v * 2f64.to_radians();
            f.q_rad_s = rng.gen_range(-rate_max..rate_max);
            f.r_rad_s = rng.gen_range(-rate_max..rate_max);
            let spec = spec_for(&f, &format!("SPIN-ROB-{k:02}"), k);
            let (auto, truth) = simulate_and_fit(&spec, f.roll, true);
            let truth_chi2 = match truth {
                Some(Ok(t)) if t.status == FitStatus::Converged => t.chi2,
                _ => f64::INFINITY,
            };
            match auto {
                Ok(a) => {
                    let ok = a.status == FitStatus::Converged
                        && a.chi2 <= truth_chi2 * (1.0 + CHI2_REL_TOL);
                    let line = format!(
                        "{:<12} χ²_ν {:>7.3} χ² {:>10.3} truth {:>10.3} {:>6.2} s  {}",
                        format!("{:?}", a.status),
                        a.reduced_chi2,
                        a.chi2,
                        truth_chi2,
                        a.elapsed_s,
                        a.start
                            .candidates
                            .get(a.start.winner)
                            .map(|c| c.label.clone())
                            .unwrap_or_default()
                    );
                    (k, f, line, ok)
                }
                Err(e) => (k, f, format!("error {e}"), false),
            }
        })
        .collect();
    let wall = t0.elapsed().as_secs_f64();
    let mut out = String::new();
    writeln!(
        out,
        "shot  S_g   V    pitch0 yaw0   q0      r0      stations  roll  result"
    )
    .unwrap();
    for (k, f, line, ok) in &rows {
        writeln!(
            out,
            "{k:>4}  {:.2}  {:>3.0}  {:+.2}  {:+.2}  {:+7.2} {:+7.2}  {:<9} {:<5} {:<4}  {line}",
            f.sg,
            f.speed_m_s,
            f.pitch_deg,
            f.yaw_deg,
            f.q_rad_s,
            f.r_rad_s,
            if f.clustered { "clustered" } else { "uniform" },
            f.roll,
            if *ok { "ok" } else { "MISS" }
        )
        .unwrap();
    }
    let reached = rows.iter().filter(|r| r.3).count();
    writeln!(
        out,
        "reached the truth-started minimum: {reached}/{N} (need {MIN_REACHED}); wall {wall:.1} s"
    )
    .unwrap();
    print!("{out}");
    assert!(reached >= MIN_REACHED, "{reached}/{N}");
}

/// Shots unlike the calibration ones: calibres 20, 40 and 57 mm (the 30 mm shell scaled) near the
/// gyroscopic margin (S_g 1.1–1.3), clustered and uniform stations, with and without roll. Not an
/// acceptance criterion of its own: it prints the outcome and asserts convergence with every
/// free term within 4σ (as the quick test). Without roll the spin is held at its true value at the
/// first station: near the margin a held spin off by the few 1e-4 of its decay before the first
/// station biases `C_mα` by several σ (seen with the launch spin: `Cm.a1` z = 4.7 on a 20 mm shot).
#[test]
#[ignore = "long: cargo test --release --test spinner -- --ignored --nocapture"]
fn spinner_margin_and_calibres() {
    let cases: Vec<Flight> = (0..12)
        .map(|k| Flight {
            cma: 2.0,
            sg: [1.1, 1.2, 1.3][k % 3],
            speed_m_s: if k % 2 == 0 { 850.0 } else { 650.0 },
            clustered: k % 4 < 2,
            roll: k % 3 == 1 || k % 5 == 0,
            pitch_deg: 1.5,
            yaw_deg: -1.0,
            q_rad_s: 10.0,
            r_rad_s: -8.0,
            // Calibres 20, 40, 57 mm, cycled independently of S_g.
            scale: [2.0 / 3.0, 4.0 / 3.0, 1.9][(k / 3) % 3],
        })
        .collect();
    let rows: Vec<TwinRow> = cases
        .into_par_iter()
        .enumerate()
        .map(|(k, f)| {
            let k = k as u64;
            let spec = spec_for(&f, &format!("SPIN-MARGIN-{k:02}"), 500 + k);
            let (fit, _) = simulate_and_fit_with(&spec, f.roll, false, true);
            (k, f, fit, true_terms(&spec))
        })
        .collect();
    let mut bad = vec![];
    for (k, f, fit, truth) in &rows {
        let line = match fit {
            Ok(fit) => {
                let mut worst: f64 = 0.0;
                let mut worst_key = String::new();
                for (key, v) in truth {
                    if let Some(e) = fit.term(key) {
                        if let Some(s) = e.sigma {
                            let z = ((e.value - v) / s).abs();
                            if z > worst {
                                worst = z;
                                worst_key = format!("{key} {:.4} ± {s:.4} (true {v})", e.value);
                            }
                        }
                    }
                }
                if fit.status != FitStatus::Converged || worst >= QUICK_Z_MAX {
                    bad.push(*k);
                }
                format!(
                    "{:?} χ²_ν {:.3} max|z| {worst:.2} [{worst_key}] S_g fit {:.3} {:.1} s  {}",
                    fit.status,
                    fit.reduced_chi2,
                    fit.stability
                        .as_ref()
                        .and_then(|s| s.gyroscopic_sg)
                        .map_or(f64::NAN, |v| v.value),
                    fit.elapsed_s,
                    fit.start
                        .candidates
                        .get(fit.start.winner)
                        .map(|c| c.label.clone())
                        .unwrap_or_default()
                )
            }
            Err(e) => {
                bad.push(*k);
                format!("error {e}")
            }
        };
        println!(
            "{k:>3} D {:.0} mm S_g {:.1} V {:.0} {} roll {}: {line}",
            1000.0 * DIAMETER_M * f.scale,
            f.sg,
            f.speed_m_s,
            if f.clustered { "clustered" } else { "uniform" },
            f.roll
        );
    }
    assert!(bad.is_empty(), "failed cases: {bad:?}");
}
