//! Spinning shells as a spark range delivers them (issue 39): roll not measured and no spin
//! given. The spin comes from the yaw motion (the tricyclic arms, `φ'_F + φ'_S = P`,
//! `P = I_xx p/(I_yy V)`, Murphy BRL 1216) or from the rifling twist (`p = 2πV/(nD)`).
//!
//! Twin experiment: shells of the 30 mm family of `tests/common/spinner.rs` scaled to 20–50 mm,
//! statically unstable (`C_mα` 1.5–3) and spun to a gyroscopic stability factor `S_g` of
//! 1.2–3, launched at 550–900 m/s with random initial angles and rates, on clustered and uniform
//! stations; roll not measured. Fitted from scratch: the aerodynamic terms of the truth (keys
//! only), `C_lp` held at its truth (no roll data to decide it), and the spin not given.
//!
//! Each shot is fitted three times: started at the true state (spin freed), with no spin given,
//! and with the twist that gave its launch spin. Measured (60 seeds): 60/60 converge from the
//! motion and from the twist at the truth-started minimum; the terms' pooled coverage
//! 66.7 % / 95.3 % (360 z-scores), the spin within 2σ of the truth in 93.3 %, the same for all
//! three.
//!
//! `RANGEFIT_SPIN_SEEDS=n` sets the seed count (default 60); `RANGEFIT_SPIN_ONLY=k` runs seed k
//! alone and prints its fit.

mod common;
use common::spinner::*;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rangefit::fit::config::FitConfigFile;
use rangefit::fit::{fit_shot, FitConfig, FitResult, FitStatus};
use rangefit::input::load_shot;
use rangefit::simulate::spec::{aero_from_file, InitialStateFile};
use rangefit::simulate::synth::{resolve_facility, simulate_shot, SimulationSpec};
use rangefit::simulate::write::write_shot;
use rangefit::simulate::{propagate, IntegratorSettings};
use rayon::prelude::*;
use std::fmt::Write as _;
use std::path::Path;

/// How the fit is told about the spin.
#[derive(Debug, Clone, Copy, PartialEq)]
enum SpinSource {
    /// Not at all: from the yaw motion.
    Motion,
    /// `[initial] twist_calibres`.
    Twist(f64),
    /// Every initial-state value at the truth at the first station, the spin freed
    /// (`settings.fit_roll`): the fit started at the true state, for the global minimum.
    Truth,
}

/// One random shell of the twin: seed `k`.
fn twin_case(k: u64) -> Flight {
    let mut rng = ChaCha8Rng::seed_from_u64(39_000 + k);
    let ang = |rng: &mut ChaCha8Rng| {
        let s = if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
        s * rng.gen_range(0.8..4.0)
    };
    let mut f = Flight {
        cma: rng.gen_range(1.5..3.0),
        sg: rng.gen_range(1.2..3.0),
        speed_m_s: rng.gen_range(550.0..900.0),
        clustered: k.is_multiple_of(2),
        roll: false,
        pitch_deg: ang(&mut rng),
        yaw_deg: ang(&mut rng),
        q_rad_s: 0.0,
        r_rad_s: 0.0,
        scale: rng.gen_range(2.0 / 3.0..5.0 / 3.0),
    };
    let (_, _, ixx, iyy) = body(&f);
    let p_m = ixx * spin_rad_s(&f) / (iyy * f.speed_m_s);
    let rate_max = p_m * f.speed_m_s * 2f64.to_radians();
    f.q_rad_s = rng.gen_range(-rate_max..rate_max);
    f.r_rad_s = rng.gen_range(-rate_max..rate_max);
    f
}

/// The twist (calibres per turn) that gives the flight's launch spin: `n = 2πV/(pD)`.
fn twist_of(f: &Flight) -> f64 {
    let (_, d, _, _) = body(f);
    2.0 * std::f64::consts::PI * f.speed_m_s / (spin_rad_s(f) * d)
}

/// The fit configuration: the spec's terms free (keys only), `C_lp` held at its truth, and the
/// spin as `source` says.
fn config(
    spec: &SimulationSpec,
    source: SpinSource,
    truth: Option<&InitialStateFile>,
) -> FitConfig {
    let mut text = format!(
        "mach_ref = {}\n[terms]\nCA = [\"a0\", \"a2\"]\nCN = [\"a1\"]\nCm = [\"a1\"]\nCmqs = [\"a0\"]\nCnp = [\"a1\"]\n[fixed]\n\"Clp.a0\" = -0.015\n",
        spec.mach_ref
    );
    match source {
        SpinSource::Twist(n) => text.push_str(&format!("[initial]\ntwist_calibres = {n}\n")),
        SpinSource::Truth => {
            let s = truth.expect("the truth start needs the true state");
            text.push_str(&format!(
                "[initial]\n{}[settings]\nfit_roll = true\n",
                common::initial_state_lines(s)
            ));
        }
        SpinSource::Motion => {}
    }
    let file: FitConfigFile = toml::from_str(&text).unwrap();
    FitConfig::from_file(file, Path::new("<spin config>")).unwrap()
}

/// The true state of a simulated shot at its first station.
fn truth_at_first_station(spec: &SimulationSpec, shot: &rangefit::input::Shot) -> InitialStateFile {
    let aero = aero_from_file(&spec.aero, spec.mach_ref).unwrap();
    let t_first = shot.observations[0].t_s;
    let prop = propagate(
        &shot.flight_context(),
        &aero,
        spec.initial.t_s,
        spec.initial.state_vector(),
        &[t_first],
        IntegratorSettings::default(),
    )
    .unwrap();
    InitialStateFile::from_state(t_first, &prop.states[0])
}

/// Simulate, write, read back and fit; the true spin at the first station.
fn simulate_and_fit(spec: &SimulationSpec, source: SpinSource) -> (Result<FitResult, String>, f64) {
    let facility = resolve_facility(spec).unwrap();
    let synthetic = simulate_shot(spec, &facility).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let written = write_shot(&synthetic, spec, &facility, dir.path()).unwrap();
    let shot = load_shot(&written.shot).unwrap();
    let st = truth_at_first_station(spec, &shot);
    let p_true = st.p_rad_s;
    let fit = fit_shot(&shot, &config(spec, source, Some(&st))).map_err(|e| e.to_string());
    (fit, p_true)
}

/// One row of the twin: seed, flight, fit, true terms, true spin at the first station.
type Row = (
    u64,
    Flight,
    Result<FitResult, String>,
    Vec<(String, f64)>,
    f64,
);

/// What the twin measured.
struct Outcome {
    rows: Vec<Row>,
    /// Pooled coverage of the terms, |z| ≤ 1 and ≤ 2.
    cover: (f64, f64),
    /// Share of the spins within 2σ of the truth.
    spin_cover2: f64,
    /// Converged fits.
    converged: usize,
    /// Slowest fit over the median.
    slow_ratio: f64,
}

fn run_twin(source_of: impl Fn(&Flight) -> SpinSource + Sync, tag: &str) -> Outcome {
    let n: u64 = std::env::var("RANGEFIT_SPIN_SEEDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(60);
    let only: Option<u64> = std::env::var("RANGEFIT_SPIN_ONLY")
        .ok()
        .and_then(|s| s.parse().ok());
    let seeds: Vec<u64> = match only {
        Some(k) => vec![k],
        None => (1..=n).collect(),
    };
    let rows: Vec<Row> = seeds
        .into_par_iter()
        .map(|k| {
            let f = twin_case(k);
            let spec = spec_for(&f, &format!("SPIN-{tag}-{k:03}"), 3900 + k);
            let (fit, p_true) = simulate_and_fit(&spec, source_of(&f));
            if only.is_some() {
                if let Ok(fit) = &fit {
                    println!("{}", rangefit::fit::result::summary::summary_text(fit));
                    println!("{}", fit.candidates_summary().join("\n"));
                }
            }
            (k, f, fit, true_terms(&spec), p_true)
        })
        .collect();
    let mut pooled = vec![];
    let mut spin_z = vec![];
    let mut times = vec![];
    let mut converged = 0;
    println!("seed  Cm   S_g   V    D_mm  stations  status     chi2_nu  time_s  p_true    p_fit ± σ       z_p    z per term");
    for (k, f, fit, truth, p_true) in &rows {
        let (_, d, _, _) = body(f);
        let mut zs = String::new();
        let (status, chi2, time, p_line, zp) = match fit {
            Ok(fit) => {
                times.push(fit.elapsed_s);
                let ok = fit.status == FitStatus::Converged;
                converged += usize::from(ok);
                for (key, v) in truth {
                    let Some(e) = fit.term(key) else { continue };
                    if e.fixed {
                        continue;
                    }
                    let z = match (ok, e.sigma) {
                        (true, Some(s)) => (e.value - v) / s,
                        _ => f64::INFINITY,
                    };
                    pooled.push(z);
                    let _ = write!(zs, "{key}:{z:+.2} ");
                }
                let p = fit
                    .initial_state
                    .values
                    .iter()
                    .find(|s| s.name == "p_rad_s")
                    .unwrap();
                let zp = match (ok, p.sigma) {
                    (true, Some(s)) => (p.value - p_true) / s,
                    _ => f64::INFINITY,
                };
                spin_z.push(zp);
                (
                    format!("{:?}", fit.status),
                    fit.reduced_chi2,
                    fit.elapsed_s,
                    format!("{:9.1} ± {:7.2}", p.value, p.sigma.unwrap_or(f64::NAN)),
                    zp,
                )
            }
            Err(e) => {
                spin_z.push(f64::INFINITY);
                pooled.extend([f64::INFINITY; 6]);
                (
                    format!("error {e}"),
                    f64::NAN,
                    f64::NAN,
                    String::new(),
                    f64::NAN,
                )
            }
        };
        println!(
            "{k:>4}  {:.2} {:.2} {:>4.0}  {:>4.1}  {:<9} {status:<10} {chi2:>7.3} {time:>7.2}  {p_true:8.1}  {p_line}  {zp:+6.2}  {zs}",
            f.cma,
            f.sg,
            f.speed_m_s,
            1000.0 * d,
            if f.clustered { "clustered" } else { "uniform" },
        );
    }
    let share = |z: &[f64], t: f64| {
        z.iter().filter(|v| v.abs() <= t).count() as f64 / z.len().max(1) as f64
    };
    times.sort_by(f64::total_cmp);
    let median = times.get(times.len() / 2).copied().unwrap_or(f64::NAN);
    let slow = times.last().copied().unwrap_or(f64::NAN);
    let out = Outcome {
        cover: (share(&pooled, 1.0), share(&pooled, 2.0)),
        spin_cover2: share(&spin_z, 2.0),
        converged,
        slow_ratio: slow / median,
        rows,
    };
    println!(
        "{tag}: converged {}/{}; terms |z| ≤ 1 {:.1} %, ≤ 2 {:.1} % (n = {}); spin within 2σ {:.1} %; median fit {median:.2} s, slowest {slow:.2} s ({:.2}× the median)",
        out.converged,
        out.rows.len(),
        100.0 * out.cover.0,
        100.0 * out.cover.1,
        pooled.len(),
        100.0 * out.spin_cover2,
        out.slow_ratio
    );
    out
}

/// Bands of the acceptance (issue 39): the terms' pooled coverage 68 ± 6 % within 1σ and
/// 95 ± 4 % within 2σ, the spin within 2σ of the truth in 95 ± 4 % (±2 binomial σ of 360 and 60
/// draws, rounded up).
const COVER1_BAND: (f64, f64) = (0.62, 0.74);
const COVER2_BAND: (f64, f64) = (0.91, 0.99);
const SPIN2_BAND: (f64, f64) = (0.91, 0.99);
/// A fit reached the global minimum when its χ² is no worse than the truth-started fit's by
/// this much (relative): the solver's χ² tolerance, with margin.
const CHI2_REL_TOL: f64 = 1e-3;

/// The twin from the motion and from the twist, each against the fit started at the true state.
#[test]
fn spin_from_the_motion_and_the_twist() {
    let truth = run_twin(|_| SpinSource::Truth, "TRUTH");
    let motion = run_twin(|_| SpinSource::Motion, "MOTION");
    let twist = run_twin(|f| SpinSource::Twist(twist_of(f)), "TWIST");
    let chi2 = |r: &Row| match &r.2 {
        Ok(f) if f.status == FitStatus::Converged => f.chi2,
        _ => f64::INFINITY,
    };
    for (o, tag) in [(&motion, "motion"), (&twist, "twist")] {
        let missed: Vec<u64> = o
            .rows
            .iter()
            .zip(&truth.rows)
            .filter(|(a, t)| !chi2(a).is_finite() || chi2(a) > chi2(t) * (1.0 + CHI2_REL_TOL))
            .map(|(a, _)| a.0)
            .collect();
        println!("{tag}: missed the truth-started minimum on {missed:?}");
        assert!(
            missed.is_empty(),
            "{tag}: seeds {missed:?} missed the global minimum"
        );
        let inside = |v: f64, b: (f64, f64)| (b.0..=b.1).contains(&v);
        assert!(
            inside(o.cover.0, COVER1_BAND),
            "{tag}: |z| ≤ 1 {:.3}",
            o.cover.0
        );
        assert!(
            inside(o.cover.1, COVER2_BAND),
            "{tag}: |z| ≤ 2 {:.3}",
            o.cover.1
        );
        assert!(
            inside(o.spin_cover2, SPIN2_BAND),
            "{tag}: spin {:.3}",
            o.spin_cover2
        );
        // Every estimated spin is said in the result.
        for r in &o.rows {
            let fit = r.2.as_ref().unwrap();
            let spin = fit.start.spin.as_ref().expect("the start names its spin");
            assert!(
                fit.start.method.contains(&spin.text()),
                "{}",
                fit.start.method
            );
        }
    }
}

/// One gun, one campaign file: six shells of the 30 mm family (`C_mα` 2, `S_g` 2, the same
/// twist) fired at 550–900 m/s, roll not measured, fitted by a campaign whose one configuration
/// gives `[initial] twist_calibres`, and the six in one multiple fit (the series shares its
/// Mach-independent coefficients). Each shot starts from its own `2πV₀/(nD)` and fits its spin;
/// the group fits every member's spin too. Truth within [`CAMPAIGN_Z_MAX`] σ everywhere.
#[test]
fn one_twist_for_a_campaign_of_spinners() {
    use rangefit::campaign::{run_campaign, Campaign, RunOptions, Silent};
    /// Truth within this many σ on each of the 6 shots' 6 terms and spin and the group's 6
    /// terms (48 z-scores: a 0.05 % tail each at 3.5σ, 2 % that one falls beyond by chance).
    const CAMPAIGN_Z_MAX: f64 = 3.5;
    let dir = tempfile::tempdir().unwrap();
    let shots_dir = dir.path().join("shots");
    let speeds = [550.0, 620.0, 690.0, 760.0, 830.0, 900.0];
    let mut twist = 0.0;
    let mut truths = vec![];
    for (k, v) in speeds.iter().enumerate() {
        let f = Flight {
            cma: 2.0,
            sg: 2.0,
            speed_m_s: *v,
            clustered: k % 2 == 0,
            scale: 1.0,
            ..twin_case(k as u64)
        };
        twist = twist_of(&f);
        let id = format!("GUN-{k:02}");
        let spec = spec_for(&f, &id, 7700 + k as u64);
        let facility = resolve_facility(&spec).unwrap();
        let synthetic = simulate_shot(&spec, &facility).unwrap();
        write_shot(&synthetic, &spec, &facility, &shots_dir).unwrap();
        truths.push((id, spec));
    }
    std::fs::write(
        dir.path().join("fit.toml"),
        format!(
            "[terms]\nCA = [\"a0\", \"a2\"]\nCN = [\"a1\"]\nCm = [\"a1\"]\nCmqs = [\"a0\"]\nCnp = [\"a1\"]\n[fixed]\n\"Clp.a0\" = -0.015\n[initial]\ntwist_calibres = {twist}\n"
        ),
    )
    .unwrap();
    let path = dir.path().join("gun.campaign.toml");
    std::fs::write(
        &path,
        "name = \"one gun\"\nshots = [\"shots/GUN-*.toml\"]\nconfig = \"fit.toml\"\n[[group]]\nname = \"series\"\nshots = [\"GUN-00\", \"GUN-01\", \"GUN-02\", \"GUN-03\", \"GUN-04\", \"GUN-05\"]\n",
    )
    .unwrap();
    let c = Campaign::load(&path).unwrap();
    let run = run_campaign(&c, RunOptions { jobs: 2 }, &Silent).unwrap();
    assert!(run.all_succeeded(), "{:?}", run.failures());
    let mut worst: f64 = 0.0;
    for (id, spec) in &truths {
        let fit = run.shot(id).and_then(|r| r.converged_fit()).unwrap();
        let spin = fit.start.spin.as_ref().expect("the start names its spin");
        assert_eq!(spin.twist_calibres, Some(twist));
        for (key, v) in true_terms(spec) {
            if let Some(e) = fit.term(&key).filter(|e| !e.fixed) {
                worst = worst.max(((e.value - v) / e.sigma.unwrap()).abs());
            }
        }
        let p = fit
            .initial_state
            .values
            .iter()
            .find(|s| s.name == "p_rad_s")
            .unwrap();
        assert!(!p.fixed, "{id}: the spin from the twist is fitted");
        // The true spin at the first station.
        let shot = load_shot(&shots_dir.join(format!("{id}.toml"))).unwrap();
        let p_true = truth_at_first_station(spec, &shot).p_rad_s;
        worst = worst.max(((p.value - p_true) / p.sigma.unwrap()).abs());
        println!(
            "{id}: start p {:.1}, fitted {:.1} ± {:.2} rad/s, χ²_ν {:.3}",
            spin.p_rad_s,
            p.value,
            p.sigma.unwrap(),
            fit.reduced_chi2
        );
    }
    let g = run.groups[0].converged_fit().expect("the series converged");
    for (key, v) in true_terms(&truths[0].1) {
        if let Some(t) = g.term_estimate(&key).filter(|e| !e.fixed) {
            let z = (t.value - v) / t.sigma.unwrap();
            println!(
                "group {key}: {:.4} ± {:.4} (z {z:+.2})",
                t.value,
                t.sigma.unwrap()
            );
            worst = worst.max(z.abs());
        }
    }
    assert!(worst < CAMPAIGN_Z_MAX, "worst |z| {worst:.2}");
}
