//! Twin experiments (style.md item 12): simulate a shot with seeded noise, fit it from scratch with
//! exactly the true terms free (the truth is never given to the fitter), and check over many seeds
//! that the reported σ's describe the scatter of the estimates.
//!
//! For each seed `k` the example spec is copied with `seed = k` (the noise, and for the finner the
//! seeded dropped cells, change; the true flight does not), written to a temporary folder with
//! [`write_shot`], read back with [`load_shot`] and fitted with [`fit_shot`]. Per free term the
//! normalised error `z = (estimate − true)/σ` is recorded, σ being the reported (χ²_ν-scaled) 1-σ.
//!
//! Acceptance (the fit issue's criteria, not to be loosened):
//! - pooled over a body's aero terms, `|z| ≤ 1` for 60–76 % and `|z| ≤ 2` for ≥ 92 % of the
//!   estimates (a Gaussian gives 68.3 % and 95.4 %; the bands allow for 30–40 seeds);
//! - per term, `|z| ≤ 2` for ≥ 80 % of the seeds;
//! - per term, (standard deviation of the estimates over seeds)/(mean reported σ) in 0.65–1.35.
//!
//! A fit whose status is not `Converged` counts as a miss in every coverage (|z| = ∞).
//!
//! These tests take minutes, so they are ignored by default:
//! `cargo test --release --test twin -- --ignored --nocapture` (seeds: `RANGEFIT_TWIN_SEEDS`,
//! default 100). Seeds run in parallel (rayon); each seed's result depends only on its seed.

mod common;
use common::{root, terms_config_text};

use rangefit::fit::config::FitConfigFile;
use rangefit::fit::{fit_shot, FitConfig, FitStatus};
use rangefit::input::load_shot;
use rangefit::physics::aero::exponent_key;
use rangefit::simulate::synth::{load_spec, resolve_facility, simulate_shot, SimulationSpec};
use rangefit::simulate::write::write_shot;
use rayon::prelude::*;
use std::fmt::Write as _;
use std::path::Path;

/// Default number of seeds per body (the criteria need ≥ 30; 100 keep the sampling scatter of
/// the std/σ ratio near ±7 %, well inside its ±35 % band).
const DEFAULT_SEEDS: u64 = 100;
/// Pooled fraction with |z| ≤ 1: the band around 68.3 %.
const COVER1_BAND: (f64, f64) = (0.60, 0.76);
/// Pooled fraction with |z| ≤ 2: at least (95.4 % less sampling scatter).
const COVER2_POOLED_MIN: f64 = 0.92;
/// Per-term fraction with |z| ≤ 2.
const COVER2_TERM_MIN: f64 = 0.80;
/// Per-term (std of estimates)/(mean σ): within ±35 % of 1.
const RATIO_BAND: (f64, f64) = (0.65, 1.35);

/// One true aerodynamic term.
struct TrueTerm {
    key: String,
    value: f64,
}

/// The outcome of one seed.
struct SeedOutcome {
    seed: u64,
    status: Option<FitStatus>,
    message: String,
    reduced_chi2: f64,
    elapsed_s: f64,
    /// Per true term: (estimate, σ) when the fit produced them.
    estimates: Vec<Option<(f64, f64)>>,
}

fn n_seeds() -> u64 {
    std::env::var("RANGEFIT_TWIN_SEEDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(DEFAULT_SEEDS)
}

fn true_terms(spec: &SimulationSpec) -> Vec<TrueTerm> {
    let mut out = vec![];
    for (coef, list) in &spec.aero {
        for [v, a, m] in list {
            out.push(TrueTerm {
                key: format!("{coef}.{}", exponent_key(*a as u32, *m as u32)),
                value: *v,
            });
        }
    }
    out
}

/// A fit configuration freeing exactly the spec's terms (their keys only, never their values).
fn config_for(spec: &SimulationSpec, extra: &str) -> FitConfig {
    let mut text = terms_config_text(spec);
    text.push_str(extra);
    let file: FitConfigFile = toml::from_str(&text).unwrap();
    FitConfig::from_file(file, Path::new("<twin config>")).unwrap()
}

fn run_seed(
    base: &SimulationSpec,
    terms: &[TrueTerm],
    config: &FitConfig,
    seed: u64,
) -> SeedOutcome {
    let mut spec = base.clone();
    spec.seed = seed;
    spec.id = format!("{}-TWIN-{seed:03}", base.id);
    let facility = resolve_facility(&spec).unwrap();
    let synthetic = simulate_shot(&spec, &facility).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let written = write_shot(&synthetic, &spec, &facility, dir.path()).unwrap();
    let shot = load_shot(&written.shot).unwrap();
    match fit_shot(&shot, config) {
        Ok(fit) => SeedOutcome {
            seed,
            status: Some(fit.status),
            message: fit.message.clone(),
            reduced_chi2: fit.reduced_chi2,
            elapsed_s: fit.elapsed_s,
            estimates: terms
                .iter()
                .map(|t| {
                    let e = fit.term(&t.key)?;
                    Some((e.value, e.sigma?))
                })
                .collect(),
        },
        Err(e) => SeedOutcome {
            seed,
            status: None,
            message: e.to_string(),
            reduced_chi2: f64::NAN,
            elapsed_s: 0.0,
            estimates: terms.iter().map(|_| None).collect(),
        },
    }
}

/// Statistics of one term over the seeds.
struct TermStats {
    key: String,
    truth: f64,
    mean_est: f64,
    std_est: f64,
    mean_sigma: f64,
    ratio: f64,
    mean_z: f64,
    cover1: f64,
    cover2: f64,
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

fn std_dev(v: &[f64]) -> f64 {
    let m = mean(v);
    (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() as f64 - 1.0)).sqrt()
}

/// Run the twin experiment of one example spec; returns the list of failed criteria.
fn twin(spec_file: &str, extra_config: &str) -> Vec<String> {
    let base = load_spec(&root().join("ranges/examples/specs").join(spec_file)).unwrap();
    let terms = true_terms(&base);
    let config = config_for(&base, extra_config);
    let n = n_seeds();
    let t0 = std::time::Instant::now();
    let outcomes: Vec<SeedOutcome> = (1..=n)
        .into_par_iter()
        .map(|k| run_seed(&base, &terms, &config, k))
        .collect();
    let wall = t0.elapsed().as_secs_f64();
    // The report is printed at once, so that two bodies run side by side do not interleave.
    let mut out = String::new();

    writeln!(
        out,
        "\n== twin {} ({} seeds, facility {}, mach_ref {}) ==",
        base.id, n, base.facility, base.mach_ref
    )
    .unwrap();
    writeln!(
        out,
        "seed  status          chi2_nu   time_s  z per term ({})",
        {
            let k: Vec<&str> = terms.iter().map(|t| t.key.as_str()).collect();
            k.join(", ")
        }
    )
    .unwrap();
    let mut failures = vec![];
    for o in &outcomes {
        let zs: Vec<String> = o
            .estimates
            .iter()
            .zip(&terms)
            .map(|(e, t)| match e {
                Some((v, s)) => format!("{:+.2}", (v - t.value) / s),
                None => "  -  ".into(),
            })
            .collect();
        writeln!(
            out,
            "{:>4}  {:<14}  {:>7.3}  {:>7.3}  {}",
            o.seed,
            o.status.map_or("error".into(), |s| format!("{s:?}")),
            o.reduced_chi2,
            o.elapsed_s,
            zs.join(" ")
        )
        .unwrap();
        if o.status != Some(FitStatus::Converged) {
            failures.push(format!("seed {}: {:?}: {}", o.seed, o.status, o.message));
        }
    }

    let mut stats = vec![];
    let mut pooled = vec![];
    for (j, t) in terms.iter().enumerate() {
        let mut est = vec![];
        let mut sig = vec![];
        let mut zs = vec![];
        for o in &outcomes {
            match (o.status, o.estimates[j]) {
                (Some(FitStatus::Converged), Some((v, s))) => {
                    est.push(v);
                    sig.push(s);
                    zs.push((v - t.value) / s);
                }
                _ => zs.push(f64::INFINITY),
            }
        }
        pooled.extend(zs.iter().copied());
        let frac = |k: f64| zs.iter().filter(|z| z.abs() <= k).count() as f64 / zs.len() as f64;
        let finite: Vec<f64> = zs.iter().copied().filter(|z| z.is_finite()).collect();
        let (mean_est, std_est, mean_sigma) = if est.len() >= 2 {
            (mean(&est), std_dev(&est), mean(&sig))
        } else {
            (f64::NAN, f64::NAN, f64::NAN)
        };
        stats.push(TermStats {
            key: t.key.clone(),
            truth: t.value,
            mean_est,
            std_est,
            mean_sigma,
            ratio: std_est / mean_sigma,
            mean_z: if finite.is_empty() {
                f64::NAN
            } else {
                mean(&finite)
            },
            cover1: frac(1.0),
            cover2: frac(2.0),
        });
    }
    let pooled1 = pooled.iter().filter(|z| z.abs() <= 1.0).count() as f64 / pooled.len() as f64;
    let pooled2 = pooled.iter().filter(|z| z.abs() <= 2.0).count() as f64 / pooled.len() as f64;

    writeln!(
        out,
        "\n{:<10} {:>11} {:>11} {:>10} {:>10} {:>6} {:>7} {:>7} {:>7}",
        "term", "true", "mean est", "std est", "mean σ", "ratio", "mean z", "cover1", "cover2"
    )
    .unwrap();
    for s in &stats {
        writeln!(
            out,
            "{:<10} {:>11.5} {:>11.5} {:>10.3e} {:>10.3e} {:>6.2} {:>+7.2} {:>6.0}% {:>6.0}%",
            s.key,
            s.truth,
            s.mean_est,
            s.std_est,
            s.mean_sigma,
            s.ratio,
            s.mean_z,
            100.0 * s.cover1,
            100.0 * s.cover2
        )
        .unwrap();
    }
    let n_failed = outcomes
        .iter()
        .filter(|o| o.status != Some(FitStatus::Converged))
        .count();
    let mean_time = mean(&outcomes.iter().map(|o| o.elapsed_s).collect::<Vec<_>>());
    writeln!(
        out,
        "pooled: |z| ≤ 1 {:.1} % (target {:.0}–{:.0} %), |z| ≤ 2 {:.1} % (target ≥ {:.0} %); \
         not converged {n_failed}/{n}; mean fit {mean_time:.2} s, wall {wall:.1} s",
        100.0 * pooled1,
        100.0 * COVER1_BAND.0,
        100.0 * COVER1_BAND.1,
        100.0 * pooled2,
        100.0 * COVER2_POOLED_MIN
    )
    .unwrap();
    for f in &failures {
        writeln!(out, "  not converged: {f}").unwrap();
    }

    print!("{out}");

    let mut failed = vec![];
    if !(COVER1_BAND.0..=COVER1_BAND.1).contains(&pooled1) {
        failed.push(format!(
            "{}: pooled |z| ≤ 1 fraction {:.3} outside {:?}",
            base.id, pooled1, COVER1_BAND
        ));
    }
    if pooled2 < COVER2_POOLED_MIN {
        failed.push(format!(
            "{}: pooled |z| ≤ 2 fraction {:.3} < {}",
            base.id, pooled2, COVER2_POOLED_MIN
        ));
    }
    for s in &stats {
        if s.cover2 < COVER2_TERM_MIN {
            failed.push(format!(
                "{} {}: |z| ≤ 2 fraction {:.3} < {}",
                base.id, s.key, s.cover2, COVER2_TERM_MIN
            ));
        }
        if !(RATIO_BAND.0..=RATIO_BAND.1).contains(&s.ratio) {
            failed.push(format!(
                "{} {}: std/σ ratio {:.3} outside {:?}",
                base.id, s.key, s.ratio, RATIO_BAND
            ));
        }
    }
    failed
}

/// Capsule (EX-CAP-01 in arf-207m): CA a0, a2, m1; CN a1; Cm a1, a3; Cmqs a0, a2.
#[test]
#[ignore = "long: cargo test --release --test twin -- --ignored --nocapture"]
fn twin_capsule_coverage() {
    let failed = twin("EX-CAP-01.toml", "");
    assert!(failed.is_empty(), "{}", failed.join("\n"));
}

/// Finner (EX-FIN-01 in spark-200m, roll measured): CA a0, a2; CN a1; Cm a1; Cmqs a0; Clp a0.
#[test]
#[ignore = "long: cargo test --release --test twin -- --ignored --nocapture"]
fn twin_finner_coverage() {
    let failed = twin("EX-FIN-01.toml", "");
    assert!(failed.is_empty(), "{}", failed.join("\n"));
}
