//! Seeded calibrations of issue 10 (ignored by default; run with
//! `cargo test --release --test calibration_extras -- --ignored --nocapture --test-threads 1`;
//! seeds: `RANGEFIT_CAL_SEEDS`, default 40). Figures are quoted in `docs/calibration.md` §4.
//!
//! Twin shots are the example specs (`ranges/examples/specs/EX-CAP-01.toml`, the reference
//! capsule's aerodynamics and facility; `EX-FIN-01.toml`, the finner) with `seed = k`, written and
//! read back as a user's shot and fitted from scratch.

mod common;
use common::{root, terms_config_text};

use rangefit::fit::at_solution::at_solution;
use rangefit::fit::config::{FitConfigFile, TermKey};
use rangefit::fit::monte_carlo::{monte_carlo, MonteCarloSettings};
use rangefit::fit::select::{select_and_fit, Criterion, SelectSettings};
use rangefit::fit::whiteness::annotate;
use rangefit::fit::{fit_shot, FitConfig};
use rangefit::input::{load_shot, Shot};
use rangefit::simulate::synth::{
    load_spec, resolve_facility, simulate_shot, write_shot, SimulationSpec,
};
use rayon::prelude::*;
use std::path::Path;

/// Seeds per calibration (the issue asks for ≥ 40).
const DEFAULT_SEEDS: u64 = 40;
/// Correct-model twins may raise the whiteness flag in at most this fraction (issue 10).
const WHITE_FLAG_MAX: f64 = 0.10;
/// Selection: true structure at least this often, a spurious term at most this often (issue 10).
const TRUE_MIN: f64 = 0.80;
/// See [`TRUE_MIN`].
const SPURIOUS_MAX: f64 = 0.20;
/// Monte Carlo σ within ±25 % of the covariance σ (issue 10).
const MC_BAND: (f64, f64) = (0.75, 1.25);

fn seeds() -> u64 {
    std::env::var("RANGEFIT_CAL_SEEDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(DEFAULT_SEEDS)
}

fn spec(name: &str) -> SimulationSpec {
    load_spec(&root().join("ranges/examples/specs").join(name)).unwrap()
}

/// A twin shot of `base` with noise seed `seed`, written to `dir` and read back.
fn twin_shot(base: &SimulationSpec, seed: u64, dir: &Path) -> Shot {
    let mut s = base.clone();
    s.seed = seed;
    s.id = format!("{}-CAL-{seed:03}", base.id);
    let facility = resolve_facility(&s).unwrap();
    let synthetic = simulate_shot(&s, &facility).unwrap();
    let written = write_shot(&synthetic, &s, &facility, dir).unwrap();
    load_shot(&written.shot).unwrap()
}

/// A fit configuration freeing exactly the spec's terms (keys only), plus `extra`.
fn true_config(spec: &SimulationSpec, extra: &str) -> FitConfig {
    let text = terms_config_text(spec) + extra;
    let file: FitConfigFile = toml::from_str(&text).unwrap();
    FitConfig::from_file(file, Path::new("<calibration config>")).unwrap()
}

/// Whiteness flag rate on correct-model twins of the capsule and the finner.
#[test]
#[ignore]
fn whiteness_false_alarms_on_correct_model_twins() {
    let mut failures = vec![];
    for (name, extra) in [("EX-CAP-01.toml", ""), ("EX-FIN-01.toml", "")] {
        let base = spec(name);
        let config = true_config(&base, extra);
        let n = seeds();
        let out: Vec<(bool, f64, f64)> = (1..=n)
            .into_par_iter()
            .map(|k| {
                let dir = tempfile::tempdir().unwrap();
                let shot = twin_shot(&base, k, dir.path());
                let mut fit = fit_shot(&shot, &config).unwrap();
                let sol = at_solution(&shot, &config, &fit).unwrap();
                annotate(&mut fit, &sol);
                let ratios: Vec<f64> = fit
                    .coefficients
                    .iter()
                    .filter_map(|c| Some(c.sigma_colored? / c.sigma?))
                    .collect();
                let min = ratios.iter().copied().fold(f64::INFINITY, f64::min);
                let max = ratios.iter().copied().fold(0.0, f64::max);
                let w = fit.whiteness.unwrap();
                if !w.white {
                    let bad: Vec<String> = w
                        .channels
                        .iter()
                        .map(|c| format!("{} rho1 {:+.2} p {:.3}", c.channel, c.rho1, c.p_value))
                        .collect();
                    println!("  seed {k}: {}", bad.join("; "));
                }
                (!w.white, min, max)
            })
            .collect();
        let flagged = out.iter().filter(|o| o.0).count();
        let rate = flagged as f64 / n as f64;
        let mut mins: Vec<f64> = out.iter().map(|o| o.1).collect();
        let mut maxs: Vec<f64> = out.iter().map(|o| o.2).collect();
        mins.sort_by(f64::total_cmp);
        maxs.sort_by(f64::total_cmp);
        println!(
            "{}: whiteness flag on {flagged}/{n} correct-model twins ({:.0} %); sigma_colored/sigma per fit: min over terms median {:.2}, max over terms median {:.2}",
            base.id,
            100.0 * rate,
            mins[mins.len() / 2],
            maxs[maxs.len() / 2]
        );
        if rate > WHITE_FLAG_MAX {
            failures.push(format!("{}: flag rate {rate:.2}", base.id));
        }
    }
    assert!(failures.is_empty(), "{failures:?}");
}

/// Stepwise selection on capsule twins: candidates {Cm.a3, Cm.a5, Cmqs.a2, Cmqs.a4, Cmqs.m1,
/// CA.a4} from the truth minus Cm.a3 and Cmqs.a2.
#[test]
#[ignore]
fn selection_on_capsule_twins() {
    let base = spec("EX-CAP-01.toml");
    let config = true_config(&base, "");
    let truth: Vec<TermKey> = config.free.clone();
    let cm3 = TermKey::parse("Cm.a3").unwrap();
    let cmq2 = TermKey::parse("Cmqs.a2").unwrap();
    let mut start = config.clone();
    start.free.retain(|k| *k != cm3 && *k != cmq2);
    let candidates: Vec<TermKey> = ["Cm.a3", "Cm.a5", "Cmqs.a2", "Cmqs.a4", "Cmqs.m1", "CA.a4"]
        .iter()
        .map(|k| TermKey::parse(k).unwrap())
        .collect();
    let n = seeds();
    let mut failures = vec![];
    for criterion in [Criterion::Bic, Criterion::Pse] {
        let settings = SelectSettings::new(candidates.clone(), criterion);
        let t0 = std::time::Instant::now();
        let chosen: Vec<Vec<String>> = (1..=n)
            .into_par_iter()
            .map(|k| {
                let dir = tempfile::tempdir().unwrap();
                let shot = twin_shot(&base, k, dir.path());
                match select_and_fit(&shot, &start, &settings) {
                    Ok(f) => f.selection.unwrap().chosen,
                    Err(e) => vec![format!("error: {e}")],
                }
            })
            .collect();
        let wall = t0.elapsed().as_secs_f64();
        let is_true =
            |c: &Vec<String>| c.len() == truth.len() && truth.iter().all(|k| c.contains(&k.key()));
        let spurious = |c: &Vec<String>| c.iter().any(|k| !truth.iter().any(|t| t.key() == *k));
        let n_true = chosen.iter().filter(|c| is_true(c)).count();
        let n_spur = chosen.iter().filter(|c| spurious(c)).count();
        println!("\n{criterion:?} on {} twins ({wall:.0} s wall):", n);
        println!("  true structure {n_true}/{n}, a spurious term {n_spur}/{n}");
        for c in &candidates {
            let k = c.key();
            let entered = chosen.iter().filter(|ch| ch.contains(&k)).count();
            println!("  {k:<9} entered {entered}/{n}");
        }
        let (ft, fs) = (n_true as f64 / n as f64, n_spur as f64 / n as f64);
        if criterion == Criterion::Bic && !(ft >= TRUE_MIN && fs <= SPURIOUS_MAX) {
            failures.push(format!("BIC: true {ft:.2}, spurious {fs:.2}"));
        }
    }
    assert!(failures.is_empty(), "{failures:?}");
}

/// Monte Carlo σ against the covariance σ on the reference capsule and finner, N = 100.
#[test]
#[ignore]
fn monte_carlo_sigma_matches_covariance() {
    let mut failures = vec![];
    for (shot, cfg) in [
        ("REF-CAP-01.toml", "ref-cap-01.fit.toml"),
        ("REF-FIN-01.toml", "ref-fin-01.fit.toml"),
    ] {
        let shot = load_shot(&root().join("tests/data/reference").join(shot)).unwrap();
        let config = FitConfig::load(&root().join("tests/data").join(cfg)).unwrap();
        let fit = fit_shot(&shot, &config).unwrap();
        let mc = monte_carlo(
            &shot,
            &config,
            &fit,
            MonteCarloSettings {
                n: 100,
                seed: 1,
                jobs: 0,
            },
            &|| {},
        )
        .unwrap();
        println!(
            "\n{}: {}/{} converged, {:.1} s",
            shot.id, mc.converged, mc.n, mc.elapsed_s
        );
        println!("  term         sigma_mc        sigma   ratio     bias/sigma");
        for t in &mc.terms {
            let s = t.sigma.unwrap();
            let r = t.sigma_mc / s;
            println!(
                "  {:<9} {:>12.4e} {:>12.4e}   {:.2}   {:+.2}",
                t.key,
                t.sigma_mc,
                s,
                r,
                t.bias / s
            );
            if !(MC_BAND.0..=MC_BAND.1).contains(&r) {
                failures.push(format!("{} {}: {r:.2}", shot.id, t.key));
            }
        }
    }
    assert!(failures.is_empty(), "{failures:?}");
}
