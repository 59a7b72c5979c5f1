//! Seeded calibrations of issue 10 (ignored by default; run with
//! `cargo test --release --test calibration_extras -- --ignored --nocapture --test-threads 1`;
//! seeds: `RANGEFIT_CAL_SEEDS`, default 40). Figures are quoted in `docs/calibration.md` §4.
//!
//! Twin shots are written and read back as a user's shot and fitted from scratch. The whiteness
//! twins are the example specs (`ranges/examples/specs/EX-CAP-01.toml`, `EX-FIN-01.toml`) with
//! `seed = k`; the selection twins and the finner twins are the reference shots' own simulation
//! cases (`tests/data/reference/<id>.truth.json`: facility, stations, σ's, initial state and
//! aerodynamics) with `seed = k` (capsule) and `seed = 1000 + k` (finner), i.e. true twins of
//! REF-CAP-01 and REF-FIN-01.

mod common;
use common::{root, terms_config_text};

use rangefit::fit::build::at_solution::at_solution;
use rangefit::fit::config::{FitConfigFile, TermKey};
use rangefit::fit::studies::monte_carlo::{monte_carlo, MonteCarloSettings};
use rangefit::fit::studies::select::{select_and_fit, Criterion, SelectSettings};
use rangefit::fit::studies::whiteness::annotate;
use rangefit::fit::{fit_shot, FitConfig};
use rangefit::input::{load_shot, Shot};
use rangefit::simulate::synth::{load_spec, resolve_facility, simulate_shot, SimulationSpec};
use rangefit::simulate::write::write_shot;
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

/// The reference shot `id`'s own simulation case (its truth file's `case`: facility, stations,
/// σ's, initial state, aerodynamics), so that twins of it are true twins of the reference shot.
fn reference_spec(id: &str) -> SimulationSpec {
    let path = root()
        .join("tests/data/reference")
        .join(format!("{id}.truth.json"));
    let mut truth: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    // The truth file's case carries the facility's description and stations (`{id, x_m}`)
    // beside the spec's fields; the spec names the stations by id.
    let case = truth["case"].as_object_mut().unwrap();
    case.remove("facility_description");
    if let Some(st) = case.get_mut("stations") {
        let ids: Vec<serde_json::Value> = st
            .as_array()
            .unwrap()
            .iter()
            .map(|s| s["id"].clone())
            .collect();
        *st = serde_json::Value::Array(ids);
    }
    let mut spec: SimulationSpec = serde_json::from_value(truth["case"].take()).unwrap();
    // The facility is found beside the truth file, as beside a spec file.
    spec.path = path;
    spec
}

/// BIC of a fit as [`select`](rangefit::fit::studies::select) ranks it: `χ² + n ln m`.
fn bic(chi2: f64, n_free: usize, m: usize) -> f64 {
    chi2 + n_free as f64 * (m as f64).ln()
}

/// Per-seed diagnostics of one BIC selection, beside cold fits (automatic start) of the true
/// model and of the true model minus each of its two selectable terms.
struct SelectionSeed {
    seed: u64,
    chosen: Vec<String>,
    /// BIC of the chosen model as the search fitted it.
    bic_chosen: f64,
    /// BIC of the true model fitted from the automatic start.
    bic_true_cold: f64,
    /// χ² of the true model in the search (warm-started) − χ² of its cold fit (None: not visited).
    warm_minus_cold: Option<f64>,
    /// χ²(true − Cmqs.a2) − χ²(true), cold fits: the term's evidence, against ln m.
    dchi2_cmq2: f64,
    /// Same for Cm.a3.
    dchi2_cm3: f64,
    /// z = estimate/σ of Cmqs.a2 in the cold true fit.
    z_cmq2: f64,
    /// Whether every cold fit converged.
    cold_ok: bool,
    /// ln m of the shot.
    ln_m: f64,
    /// Models of the search whose fit did not converge.
    not_converged: usize,
    /// Models fitted by the search.
    n_models: usize,
}

/// Stepwise selection on twins of the reference capsule REF-CAP-01 (its own truth case: facility
/// `ref-arf-207m`, 48 stations, σ's and initial state; only the noise seed changes): candidates
/// {Cm.a3, Cm.a5, Cmqs.a2, Cmqs.a4, Cmqs.m1, CA.a4} from the truth minus Cm.a3 and Cmqs.a2. With
/// BIC each seed is also checked against cold fits: a miss is the data's power when the missed
/// term's Δχ² is below the penalty ln m, a search defect when the cold true model has a lower
/// BIC than the model chosen.
#[test]
#[ignore]
fn selection_on_capsule_twins() {
    let base = reference_spec("REF-CAP-01");
    let config = true_config(&base, "");
    let truth: Vec<TermKey> = config.free.clone();
    let cm3 = TermKey::parse("Cm.a3").unwrap();
    let cmq2 = TermKey::parse("Cmqs.a2").unwrap();
    let mut start = config.clone();
    start.free.retain(|k| *k != cm3 && *k != cmq2);
    let without = |k: TermKey| {
        let mut c = config.clone();
        c.free.retain(|j| *j != k);
        c
    };
    let (no_cm3, no_cmq2) = (without(cm3), without(cmq2));
    let candidates: Vec<TermKey> = ["Cm.a3", "Cm.a5", "Cmqs.a2", "Cmqs.a4", "Cmqs.m1", "CA.a4"]
        .iter()
        .map(|k| TermKey::parse(k).unwrap())
        .collect();
    let truth_keys: Vec<String> = truth.iter().map(|k| k.key()).collect();
    let is_true =
        |c: &Vec<String>| c.len() == truth_keys.len() && truth_keys.iter().all(|k| c.contains(k));
    let spurious = |c: &Vec<String>| c.iter().any(|k| !truth_keys.contains(k));
    let n = seeds();
    let mut failures = vec![];
    for criterion in [Criterion::Bic, Criterion::Pse] {
        let settings = SelectSettings::new(candidates.clone(), criterion);
        let t0 = std::time::Instant::now();
        let rows: Vec<SelectionSeed> = (1..=n)
            .into_par_iter()
            .map(|k| {
                let dir = tempfile::tempdir().unwrap();
                let shot = twin_shot(&base, k, dir.path());
                let fit = select_and_fit(&shot, &start, &settings).unwrap();
                let sel = fit.selection.unwrap();
                let m = fit.n_residuals;
                let rec = |terms: &[String]| {
                    sel.models.iter().find(|r| {
                        r.terms.len() == terms.len() && terms.iter().all(|t| r.terms.contains(t))
                    })
                };
                let chosen_rec = rec(&sel.chosen).unwrap();
                let mut row = SelectionSeed {
                    seed: k,
                    chosen: sel.chosen.clone(),
                    bic_chosen: bic(chosen_rec.chi2.unwrap(), chosen_rec.n_free, m),
                    bic_true_cold: f64::NAN,
                    warm_minus_cold: None,
                    dchi2_cmq2: f64::NAN,
                    dchi2_cm3: f64::NAN,
                    z_cmq2: f64::NAN,
                    cold_ok: true,
                    ln_m: (m as f64).ln(),
                    not_converged: sel.models.iter().filter(|r| !r.converged).count(),
                    n_models: sel.models.len(),
                };
                if criterion == Criterion::Bic {
                    let t = fit_shot(&shot, &config).unwrap();
                    let a = fit_shot(&shot, &no_cmq2).unwrap();
                    let b = fit_shot(&shot, &no_cm3).unwrap();
                    row.cold_ok = [&t, &a, &b].iter().all(|f| f.status.is_success());
                    row.bic_true_cold = bic(t.chi2, t.n_free, t.n_residuals);
                    row.warm_minus_cold = rec(&truth_keys).and_then(|r| Some(r.chi2? - t.chi2));
                    row.dchi2_cmq2 = a.chi2 - t.chi2;
                    row.dchi2_cm3 = b.chi2 - t.chi2;
                    let e = t.term("Cmqs.a2").unwrap();
                    row.z_cmq2 = e.value / e.sigma_crb.unwrap();
                }
                row
            })
            .collect();
        let wall = t0.elapsed().as_secs_f64();
        let chosen: Vec<&Vec<String>> = rows.iter().map(|r| &r.chosen).collect();
        let n_true = chosen.iter().filter(|c| is_true(c)).count();
        let n_spur = chosen.iter().filter(|c| spurious(c)).count();
        println!("\n{criterion:?} on {n} twins of REF-CAP-01 ({wall:.0} s wall):");
        println!("  true structure {n_true}/{n}, a spurious term {n_spur}/{n}");
        for c in &candidates {
            let k = c.key();
            let entered = chosen.iter().filter(|ch| ch.contains(&k)).count();
            println!("  {k:<9} entered {entered}/{n}");
        }
        if criterion == Criterion::Bic {
            println!(
                "  seed  chosen − truth / truth − chosen       dχ²(Cmqs.a2) dχ²(Cm.a3)  ln m   z(Cmqs.a2)  BIC chosen − BIC true(cold)  warm − cold χ²(true)"
            );
            let mut power = 0;
            let mut search = 0;
            for r in &rows {
                let extra: Vec<&String> = r
                    .chosen
                    .iter()
                    .filter(|k| !truth_keys.contains(k))
                    .collect();
                let lost: Vec<&String> = truth_keys
                    .iter()
                    .filter(|k| !r.chosen.contains(k))
                    .collect();
                let d = r.bic_chosen - r.bic_true_cold;
                // The search missed a better model (beyond the fits' χ² tolerance).
                let defect = d > 1e-3 * r.bic_true_cold.abs().max(1.0);
                if defect {
                    search += 1;
                } else if !is_true(&r.chosen) {
                    power += 1;
                }
                println!(
                    "  {:>4}  +{:?} −{:?}  {:>10.2} {:>10.2}  {:.2}  {:>+8.2}  {:>+10.3}{}  {}{}",
                    r.seed,
                    extra,
                    lost,
                    r.dchi2_cmq2,
                    r.dchi2_cm3,
                    r.ln_m,
                    r.z_cmq2,
                    d,
                    if defect { " SEARCH" } else { "" },
                    r.warm_minus_cold
                        .map(|v| format!("{v:+.3}"))
                        .unwrap_or_else(|| "not visited".into()),
                    if r.cold_ok {
                        ""
                    } else {
                        "  (a cold fit did not converge)"
                    }
                );
            }
            let nc: usize = rows.iter().map(|r| r.not_converged).sum();
            let nm: usize = rows.iter().map(|r| r.n_models).sum();
            println!("  models fitted by the searches: {nm}, not converged: {nc}");
            let below = rows.iter().filter(|r| r.dchi2_cmq2 < r.ln_m).count();
            let below3 = rows.iter().filter(|r| r.dchi2_cm3 < r.ln_m).count();
            let mut zs: Vec<f64> = rows.iter().map(|r| r.z_cmq2).collect();
            zs.sort_by(f64::total_cmp);
            println!(
                "  misses: {power} where the chosen model's BIC ≤ the true model's (power), {search} where the cold true model is better (search)"
            );
            println!(
                "  dχ²(Cmqs.a2) < ln m in {below}/{n} seeds, dχ²(Cm.a3) < ln m in {below3}/{n}; median z(Cmqs.a2) {:.2}",
                zs[zs.len() / 2]
            );
            if search > 0 {
                failures.push(format!("BIC: {search} search defects"));
            }
        }
        let (ft, fs) = (n_true as f64 / n as f64, n_spur as f64 / n as f64);
        if criterion == Criterion::Bic && !(ft >= TRUE_MIN && fs <= SPURIOUS_MAX) {
            failures.push(format!("BIC: true {ft:.2}, spurious {fs:.2}"));
        }
    }
    assert!(failures.is_empty(), "{failures:?}");
}

/// Robust σ of a sample: 1.4826 × the median absolute deviation (the σ of a Gaussian).
fn robust_sigma(xs: &[f64]) -> f64 {
    let m = common::median(xs);
    1.4826 * common::median(&xs.iter().map(|x| (x - m).abs()).collect::<Vec<_>>())
}

/// Monte Carlo σ against the covariance σ on the reference capsule and finner, N = 100. Also
/// printed: the robust σ (1.4826 MAD) of the refits, the refits that did not converge (with a
/// second refit of the same replica started at the fitted spin), and the replicas' noise beside the
/// covariance's (stated σ × √χ²_ν).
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
        let settings = MonteCarloSettings {
            n: 100,
            seed: 1,
            jobs: 0,
        };
        let mc = monte_carlo(&shot, &config, &fit, settings, &|| {}).unwrap();
        println!(
            "\n{}: {}/{} converged, {:.1} s; fit chi2_nu {:.3}",
            shot.id, mc.converged, mc.n, mc.elapsed_s, fit.reduced_chi2
        );
        let r = &fit.residual_rms;
        println!(
            "  replica noise x,y,z mm {:?}, pitch,yaw deg {:?}; stated σ × √χ²_ν: {:.3} mm, {:.4} deg (residual rms x,y,z {:?} {:?} {:?})",
            &mc.noise[0..3],
            &mc.noise[3..5],
            1000.0 * shot.observations[0].sigma[0] * fit.reduced_chi2.sqrt(),
            shot.observations[0].sigma[3].to_degrees() * fit.reduced_chi2.sqrt(),
            r.x_mm,
            r.y_mm,
            r.z_mm
        );
        println!("  term         sigma_mc        sigma   ratio  robust ratio  bias/sigma  min..max of refits (in sigma from the fit)");
        for t in &mc.terms {
            let s = t.sigma.unwrap();
            let ratio = t.sigma_mc / s;
            let lo = t.samples.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = t.samples.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            println!(
                "  {:<9} {:>12.4e} {:>12.4e}   {:.2}   {:.2}          {:+.2}       {:+.1} .. {:+.1}",
                t.key,
                t.sigma_mc,
                s,
                ratio,
                robust_sigma(&t.samples) / s,
                t.bias / s,
                (lo - t.value) / s,
                (hi - t.value) / s
            );
            if !(MC_BAND.0..=MC_BAND.1).contains(&ratio) {
                failures.push(format!("{} {}: {ratio:.2}", shot.id, t.key));
            }
        }
        let p_fit = fit.initial_state.get("p_rad_s").unwrap_or(0.0);
        for f in &mc.failures {
            let rep = rangefit::fit::studies::monte_carlo::replica(
                &shot,
                &fit,
                settings.seed,
                f.replica as u64,
            )
            .unwrap();
            let mut cfg = config.clone();
            cfg.mach_ref = Some(fit.mach_ref);
            let r = fit_shot(&rep, &cfg).unwrap();
            cfg.initial.insert(rangefit::fit::StateParam::P, p_fit);
            let warm = fit_shot(&rep, &cfg).unwrap();
            println!(
                "  replica {:>3}: {:?} after {} it, chi2_nu {:.2}, p {:+.2} rad/s (fit {:+.2}), Clp.a0 {:+.4}; start '{}'; started at p = {:+.2}: {:?}, chi2_nu {:.3}, p {:+.2}, Clp.a0 {:+.4}",
                f.replica,
                r.status,
                r.iterations,
                r.reduced_chi2,
                r.initial_state.get("p_rad_s").unwrap_or(f64::NAN),
                p_fit,
                r.term("Clp.a0").map(|c| c.value).unwrap_or(f64::NAN),
                f.start,
                p_fit,
                warm.status,
                warm.reduced_chi2,
                warm.initial_state.get("p_rad_s").unwrap_or(f64::NAN),
                warm.term("Clp.a0").map(|c| c.value).unwrap_or(f64::NAN),
            );
            for c in r.candidates_summary() {
                println!("      {c}");
            }
            let h: Vec<String> = r
                .history
                .iter()
                .rev()
                .take(4)
                .rev()
                .map(|it| format!("{:.4} (λ {:.0e})", it.chi2, it.lambda))
                .collect();
            println!(
                "      last accepted chi2: {}; p sigma {:.1} rad/s, Clp.a0 sigma {:.2}",
                h.join(", "),
                r.initial_state
                    .values
                    .iter()
                    .find(|v| v.name == "p_rad_s")
                    .and_then(|v| v.sigma)
                    .unwrap_or(f64::NAN),
                r.term("Clp.a0").and_then(|c| c.sigma).unwrap_or(f64::NAN)
            );
        }
    }
    assert!(failures.is_empty(), "{failures:?}");
}

/// One converged twin fit: (value, σ) per free term, x residual RMS (mm), χ²_ν.
type TwinFit = (Vec<(f64, f64)>, f64, f64);

/// Twins of the reference finner REF-FIN-01 (its own truth case, stated σ's): the scatter of the
/// estimates over seeds against the mean covariance σ, i.e. which σ is right when the Monte Carlo
/// σ and the covariance σ disagree.
#[test]
#[ignore]
fn finner_twin_scatter_vs_covariance() {
    let base = reference_spec("REF-FIN-01");
    let config = FitConfig::load(&root().join("tests/data/ref-fin-01.fit.toml")).unwrap();
    let n = seeds();
    let fits: Vec<Option<TwinFit>> = (1..=n)
        .into_par_iter()
        .map(|k| {
            let dir = tempfile::tempdir().unwrap();
            let shot = twin_shot(&base, 1000 + k, dir.path());
            let f = fit_shot(&shot, &config).unwrap();
            f.status.is_success().then(|| {
                (
                    f.coefficients
                        .iter()
                        .filter(|c| !c.fixed)
                        .map(|c| (c.value, c.sigma.unwrap()))
                        .collect(),
                    f.residual_rms.x_mm.unwrap(),
                    f.reduced_chi2,
                )
            })
        })
        .collect();
    let ok: Vec<&TwinFit> = fits.iter().flatten().collect();
    let keys: Vec<String> = config.free.iter().map(|k| k.key()).collect();
    let mut xs_rms: Vec<f64> = ok.iter().map(|o| o.1).collect();
    xs_rms.sort_by(f64::total_cmp);
    println!(
        "\nREF-FIN-01 twins: {}/{n} converged; x residual rms median {:.3} mm (5–95 % {:.3}–{:.3}), stated 0.5 mm",
        ok.len(),
        xs_rms[xs_rms.len() / 2],
        xs_rms[xs_rms.len() / 20],
        xs_rms[xs_rms.len() * 19 / 20]
    );
    println!("  term        std est    mean sigma   ratio   robust std / mean sigma");
    for (j, key) in keys.iter().enumerate() {
        let v: Vec<f64> = ok.iter().map(|o| o.0[j].0).collect();
        let nf = v.len() as f64;
        let m = v.iter().sum::<f64>() / nf;
        let sd = (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (nf - 1.0)).sqrt();
        let ms = ok.iter().map(|o| o.0[j].1).sum::<f64>() / nf;
        println!(
            "  {key:<9} {sd:>11.4e} {ms:>11.4e}   {:.2}   {:.2}",
            sd / ms,
            robust_sigma(&v) / ms
        );
    }
}
