//! Twin calibration of coefficient tables (issue 18): campaigns of four capsule shots whose true
//! C_mqs is the 5-knot cubic of `tests/data/tables/T-CAP.toml` (the Genesis curve at Mach 2.5),
//! fired at four amplitudes (α_t up to ~18, 24, 31 and 36°), fitted alone and then as one multiple
//! fit with the same table free; the joint fit's knots and its planar effective damping at three
//! amplitudes inside the data are compared with the truth in units of their statistical σ.
//!
//! Ignored (minutes): `cargo test --release --test tables_calibration -- --ignored --nocapture`;
//! `RANGEFIT_TABLE_SEEDS` sets the number of campaigns (default 60), `RANGEFIT_TABLE_SEED_FROM` the
//! first (0).
//!
//! Asserted: |z| ≤ 1 in 68 ± 6 % and |z| ≤ 2 in 95 ± 4 % of the pooled knots and effective
//! dampings (the bands), and every group converged. A second test flies a variant whose
//! truth has a stable limit cycle inside the data and compares the joint fit's cycle with it; two more
//! check that model selection picks the table over polynomial terms on these campaigns (one
//! campaign, not ignored; and over many).

mod common;

use common::root;
use rangefit::analysis::coefficients::FittedCoefficients;
use rangefit::analysis::stability::planar_table_weights;
use rangefit::fit::config::FitConfigFile;
use rangefit::fit::{fit_group, fit_shot, FitConfig, FitResult, FitStatus};
use rangefit::input::{load_shot, Shot};
use rangefit::physics::Coefficient;
use rangefit::simulate::synth::{load_spec, resolve_facility, simulate_shot};
use rangefit::simulate::write::write_shot;
use rayon::prelude::*;
use std::path::Path;

/// The campaigns' seeds: `RANGEFIT_TABLE_SEEDS` of them (default `default`) from
/// `RANGEFIT_TABLE_SEED_FROM` (default 0), e.g. `RANGEFIT_TABLE_SEED_FROM=25 RANGEFIT_TABLE_SEEDS=1`
/// to rerun one campaign.
fn seeds(default: u64) -> std::ops::Range<u64> {
    let var = |name: &str, d: u64| {
        std::env::var(name)
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(d)
    };
    let from = var("RANGEFIT_TABLE_SEED_FROM", 0);
    from..from + var("RANGEFIT_TABLE_SEEDS", default)
}

/// The four shots' initial pitch / yaw, deg (α_t reaches ~18, 24, 31 and 36°).
const ANGLES: [(f64, f64); 4] = [(9.0, -2.0), (14.0, -4.0), (19.0, -6.0), (24.0, -8.0)];
/// Amplitudes of the effective damping compared, deg: inside every campaign's data.
const AMPLITUDES_DEG: [f64; 3] = [8.0, 15.0, 22.0];

fn config() -> FitConfig {
    let text = "mach_ref = 2.5\n[terms]\nCA = [\"a0\", \"a2\", \"m1\"]\nCN = [\"a1\"]\nCm = [\"a1\", \"a3\"]\n\
                [tables.Cmqs]\nalpha_deg = [0, 6, 12, 18, 30]\ninterpolation = \"cubic\"\n";
    let f: FitConfigFile = toml::from_str(text).unwrap();
    FitConfig::from_file(f, Path::new("<table calibration>")).unwrap()
}

/// The four shots of campaign `seed` (ids `<prefix><seed>-<i>`, noise seeds from `noise_base`),
/// with the twin's C_mqs values replaced by `cmqs` when given.
fn fly(
    seed: u64,
    dir: &Path,
    (prefix, noise_base): (&str, u64),
    cmqs: Option<&[f64]>,
) -> Vec<Shot> {
    let mut base = load_spec(&root().join("tests/data/tables/T-CAP.toml")).unwrap();
    if let Some(v) = cmqs {
        base.tables.get_mut("Cmqs").unwrap().values = Some(v.to_vec());
    }
    ANGLES
        .iter()
        .enumerate()
        .map(|(i, (pitch, yaw))| {
            let mut spec = base.clone();
            spec.id = format!("{prefix}{seed}-{i}");
            spec.seed = noise_base + 10 * seed + i as u64;
            spec.initial.pitch_deg = *pitch;
            spec.initial.yaw_deg = *yaw;
            let facility = resolve_facility(&spec).unwrap();
            let synthetic = simulate_shot(&spec, &facility).unwrap();
            let written = write_shot(&synthetic, &spec, &facility, dir).unwrap();
            load_shot(&written.shot).unwrap()
        })
        .collect()
}

/// The z-scores of the knots as a group's total uncertainty takes them, over the campaigns run.
static TOTAL_Z: std::sync::Mutex<Vec<f64>> = std::sync::Mutex::new(Vec::new());

/// One campaign: the z-scores of the joint fit's free knots and effective dampings, or why not.
fn campaign(seed: u64, truth: &[f64]) -> Result<Vec<f64>, String> {
    let dir = tempfile::tempdir().unwrap();
    let shots = fly(seed, dir.path(), ("T", 10_000), None);
    let cfg = config();
    let singles: Vec<Option<FitResult>> = shots.iter().map(|s| fit_shot(s, &cfg).ok()).collect();
    let refs: Vec<&Shot> = shots.iter().collect();
    let g = fit_group("all", &refs, &cfg, &singles).map_err(|e| e.to_string())?;
    if g.status != FitStatus::Converged {
        let h: Vec<String> = g.members[0]
            .history
            .iter()
            .map(|r| format!("{:.4}", r.chi2))
            .collect();
        return Err(format!(
            "seed {seed}: group {} (χ² history {})",
            g.message,
            h.join(" ")
        ));
    }
    let mut z = vec![];
    let grid = &g.members[0].tables[0];
    for (k, t) in truth.iter().enumerate() {
        let key = rangefit::fit::config::TermKey::knot_of(grid, k).key();
        let c = g.coefficients.iter().find(|c| c.key == key).unwrap();
        if let Some(s) = c.sigma {
            z.push((c.value - t) / s);
        }
    }
    // For the record (printed, not asserted): the same knots as the campaign's default
    // `uncertainty = "total"` takes them, the random-effects values with σ_total.
    let total = g.shared_terms(rangefit::fit::result::group::Uncertainty::Total);
    let mut z_total = vec![];
    for (k, t) in truth.iter().enumerate() {
        let key = rangefit::fit::config::TermKey::knot_of(grid, k).key();
        if let Some(c) = total.coefficients.iter().find(|c| c.key == key) {
            if let (Some(s), rangefit::fit::result::group::Uncertainty::Total) =
                (c.sigma, total.used)
            {
                z_total.push((c.value - t) / s);
            }
        }
    }
    TOTAL_Z.lock().unwrap().extend(z_total);
    let fitted = FittedCoefficients::of_group(&g);
    for a in AMPLITUDES_DEG {
        let w = planar_table_weights(grid, a.to_radians(), 2.5);
        let t: f64 = w.iter().zip(truth).map(|(w, c)| w * c).sum();
        let tw = fitted.table_weights(Coefficient::Cmqs, |g| {
            planar_table_weights(g, a.to_radians(), 2.5)
        });
        let e = fitted.functional(|k| FittedCoefficients::knot_weight(&tw, k));
        z.push((e.value - t) / e.sigma.unwrap());
    }
    Ok(z)
}

#[test]
#[ignore = "minutes: run with --ignored --nocapture"]
fn table_twins_are_calibrated() {
    let seeds = seeds(60);
    let n = seeds.end - seeds.start;
    let truth = load_spec(&root().join("tests/data/tables/T-CAP.toml"))
        .unwrap()
        .tables["Cmqs"]
        .values
        .clone()
        .unwrap();
    let t0 = std::time::Instant::now();
    let results: Vec<Result<Vec<f64>, String>> =
        seeds.into_par_iter().map(|s| campaign(s, &truth)).collect();
    let failed: Vec<&String> = results.iter().filter_map(|r| r.as_ref().err()).collect();
    let z: Vec<Vec<f64>> = results
        .iter()
        .filter_map(|r| r.as_ref().ok().cloned())
        .collect();
    let share = |col: Option<usize>, k: f64| {
        let v: Vec<f64> = match col {
            Some(c) => z.iter().filter_map(|r| r.get(c).copied()).collect(),
            None => z.iter().flatten().copied().collect(),
        };
        100.0 * v.iter().filter(|x| x.abs() <= k).count() as f64 / v.len().max(1) as f64
    };
    println!(
        "{n} campaigns, {} converged, {:.0} s",
        z.len(),
        t0.elapsed().as_secs_f64()
    );
    let labels = [
        "Cmqs@a0",
        "Cmqs@a6",
        "Cmqs@a12",
        "Cmqs@a18",
        "Cmqs@a30",
        "C_eff(8°)",
        "C_eff(15°)",
        "C_eff(22°)",
    ];
    for (c, l) in labels.iter().enumerate() {
        println!(
            "  {l:<11} |z|≤1 {:5.1} %  |z|≤2 {:5.1} %",
            share(Some(c), 1.0),
            share(Some(c), 2.0)
        );
    }
    let (p1, p2) = (share(None, 1.0), share(None, 2.0));
    println!("  pooled      |z|≤1 {p1:5.1} %  |z|≤2 {p2:5.1} %");
    let zt = TOTAL_Z.lock().unwrap();
    let within =
        |k: f64| 100.0 * zt.iter().filter(|x| x.abs() <= k).count() as f64 / zt.len().max(1) as f64;
    println!(
        "  knots as uncertainty = \"total\" takes them (random effects, σ_total; {} knots): |z|≤1 {:5.1} %  |z|≤2 {:5.1} %",
        zt.len(),
        within(1.0),
        within(2.0)
    );
    for f in &failed {
        println!("  failed: {f}");
    }
    assert!(failed.is_empty(), "{} campaigns failed", failed.len());
    assert!((p1 - 68.0).abs() <= 6.0, "|z| ≤ 1 in {p1:.1} %");
    assert!((p2 - 95.0).abs() <= 4.0, "|z| ≤ 2 in {p2:.1} %");
}

/// A variant of the twin whose true damping table dips deeper (knots 0, 6, 12, 18, 30°: +0.2,
/// −0.2, −0.9, −0.2, +0.1), so that ξ = 2C_A0 − C_Nα + 13.6 C_mqs,eff falls through zero near
/// 12.6°: a stable limit cycle inside the data of every shot. The joint fit's cycle at Mach 2.5 is
/// compared with the truth's in units of its implicit-function σ (`StabilityModel::limit_cycles`).
const CYCLE_TRUTH: [f64; 5] = [0.2, -0.2, -0.9, -0.2, 0.1];

/// The true static terms of T-CAP.toml, by key.
const TRUE_STATIC: [(&str, f64); 6] = [
    ("CA.a0", 1.55),
    ("CA.a2", -1.2),
    ("CA.m1", -0.10),
    ("CN.a1", 0.25),
    ("Cm.a1", -0.12),
    ("Cm.a3", 0.05),
];

/// Per true cycle inside a campaign's data: whether it is stable, and the z of the fitted one.
type CycleZ = Vec<(bool, Option<f64>)>;

/// One campaign: for each true cycle inside the data, whether it is stable and the z of the
/// fitted cycle of the same kind nearest it (`None` when the fit has no such cycle).
fn cycle_campaign(seed: u64, truth: &[f64]) -> Result<CycleZ, String> {
    use rangefit::analysis::stability::result::StabilitySource;
    use rangefit::analysis::stability::StabilityModel;
    use rangefit::fit::result::group::Uncertainty;
    let dir = tempfile::tempdir().unwrap();
    let shots = fly(seed, dir.path(), ("L", 20_000), Some(truth));
    let cfg = config();
    let singles: Vec<Option<FitResult>> = shots.iter().map(|s| fit_shot(s, &cfg).ok()).collect();
    let refs: Vec<&Shot> = shots.iter().collect();
    let g = fit_group("all", &refs, &cfg, &singles).map_err(|e| e.to_string())?;
    if !g.status.is_success() {
        let members: Vec<String> = singles
            .iter()
            .map(|s| {
                s.as_ref().map_or("error".into(), |f| {
                    format!("{} χ²_ν {:.2}", f.status, f.reduced_chi2)
                })
            })
            .collect();
        return Err(format!(
            "seed {seed}: group {} (single fits: {})",
            g.message,
            members.join("; ")
        ));
    }
    let src = StabilitySource::of_group(&g, Uncertainty::Statistical).unwrap();
    let grid = &g.members[0].tables[0];
    let true_terms: Vec<_> = g
        .coefficients
        .iter()
        .map(|c| {
            let mut t = c.clone();
            t.value = match TRUE_STATIC.iter().find(|(k, _)| *k == c.key) {
                Some((_, v)) => *v,
                None => {
                    let k = (0..grid.n_knots())
                        .find(|&k| rangefit::fit::config::TermKey::knot_of(grid, k) == c.term_key())
                        .unwrap();
                    truth[k]
                }
            };
            t.sigma = None;
            t
        })
        .collect();
    let truth_model = StabilityModel {
        coefficients: FittedCoefficients::new(g.mach_ref, &true_terms, &g.correlation)
            .with_tables(&g.members[0].tables),
        ..src.model.clone()
    };
    let reach = g.alpha_t_range_deg[1].to_radians();
    let fitted = src.model.limit_cycles(2.5);
    Ok(truth_model
        .limit_cycles(2.5)
        .iter()
        .filter(|t| t.amplitude_rad <= reach)
        .map(|t| {
            let z = fitted
                .iter()
                .filter(|f| f.stable == t.stable)
                .min_by(|a, b| {
                    (a.amplitude_rad - t.amplitude_rad)
                        .abs()
                        .total_cmp(&(b.amplitude_rad - t.amplitude_rad).abs())
                })
                .and_then(|f| f.sigma_rad.map(|s| (f.amplitude_rad - t.amplitude_rad) / s));
            (t.stable, z)
        })
        .collect())
}

#[test]
#[ignore = "minutes: run with --ignored --nocapture"]
fn table_limit_cycles_are_found_within_two_sigma() {
    cycle_twins(&CYCLE_TRUTH, 1);
}

/// A truth whose damping turns twice (knots 0, 6, 12, 18, 30°: −0.6, +0.1, +0.3, −0.9, −0.9): ξ
/// rises through zero near 9.7° (an unstable cycle: smaller oscillations decay, larger grow) and
/// falls through zero near 23.5° (a stable one), both inside the data; the four shots start on
/// both sides of each.
const TWO_CYCLES_TRUTH: [f64; 5] = [-0.6, 0.1, 0.3, -0.9, -0.9];

#[test]
#[ignore = "minutes: run with --ignored --nocapture"]
fn table_unstable_and_stable_cycles_are_found_and_classified() {
    cycle_twins(&TWO_CYCLES_TRUTH, 2);
}

/// The cycle twins of `truth` (which has `per_campaign` cycles inside the data) over
/// `RANGEFIT_TABLE_SEEDS` campaigns: every true cycle has a fitted one of its kind, within 2σ in
/// at least 90 % of them (95 % expected; 90 % is 2.5 binomial σ below it at 120 cycles), per kind.
fn cycle_twins(truth: &[f64], per_campaign: usize) {
    let seeds = seeds(60);
    let n = seeds.end - seeds.start;
    let results: Vec<Result<CycleZ, String>> = seeds
        .into_par_iter()
        .map(|s| cycle_campaign(s, truth))
        .collect();
    let ok: Vec<&CycleZ> = results.iter().filter_map(|r| r.as_ref().ok()).collect();
    for r in results.iter().filter_map(|r| r.as_ref().err()) {
        println!("  failed: {r}");
    }
    assert!(
        ok.iter().all(|v| v.len() == per_campaign),
        "true cycles inside the data per campaign"
    );
    for stable in [false, true] {
        let cycles: Vec<Option<f64>> = ok
            .iter()
            .flat_map(|v| v.iter().filter(|c| c.0 == stable).map(|c| c.1))
            .collect();
        if cycles.is_empty() {
            continue;
        }
        let missed = cycles.iter().filter(|z| z.is_none()).count();
        let within = |k: f64| {
            cycles
                .iter()
                .filter(|z| z.is_some_and(|z| z.abs() <= k))
                .count()
        };
        let kind = if stable { "stable" } else { "unstable" };
        println!(
            "{n} campaigns, {} fitted; {} true {kind} cycles inside the data: {missed} without a fitted cycle of their kind, |z| ≤ 1 {:.1} %, |z| ≤ 2 {:.1} %",
            ok.len(),
            cycles.len(),
            100.0 * within(1.0) as f64 / cycles.len() as f64,
            100.0 * within(2.0) as f64 / cycles.len() as f64
        );
        assert_eq!(
            missed, 0,
            "{kind} cycles without a fitted one of their kind"
        );
        assert!(
            within(2.0) as f64 >= 0.9 * cycles.len() as f64,
            "{} of {} {kind} cycles within 2σ",
            within(2.0),
            cycles.len()
        );
    }
    assert_eq!(ok.len() as u64, n, "every campaign fitted");
}

/// `[select]` with the 5-knot table offered beside polynomial candidates of C_mqs, from the linear
/// C_mqs.a0: `(candidates, table)` as configuration text.
const SELECT_TEXT: &str = "mach_ref = 2.5\n[terms]\nCA = [\"a0\", \"a2\", \"m1\"]\nCN = [\"a1\"]\nCm = [\"a1\", \"a3\"]\nCmqs = [\"a0\"]\n\
     [select]\ncandidates = { Cmqs = [\"a2\", \"a4\", \"a6\"] }\n\
     [select.tables.Cmqs]\nalpha_deg = [0, 6, 12, 18, 30]\ninterpolation = \"cubic\"\n";

fn select_settings() -> (FitConfig, rangefit::fit::studies::select::SelectSettings) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("select.toml");
    std::fs::write(&path, SELECT_TEXT).unwrap();
    let (config, select) = rangefit::fit::studies::select::load_config(&path).unwrap();
    (config, select.unwrap())
}

/// Model selection between the table and polynomial terms of the same coefficient (issue 18): on
/// a campaign of the table twin (four shots, α_t to 18–36°, fitted together) BIC picks the table
/// over the best polynomial C_mqs the stepwise search finds; on REF-CAP-01, whose truth is
/// polynomial (C_mqs a0 + a2 α_t²), it keeps the polynomial.
#[test]
fn selection_picks_the_table_on_table_shots_and_keeps_the_polynomial_otherwise() {
    use rangefit::fit::result::studies::Step;
    use rangefit::fit::studies::select::{select_and_fit, select_group};
    let (config, settings) = select_settings();
    let dir = tempfile::tempdir().unwrap();
    let shots = fly(3, dir.path(), ("S", 30_000), None);
    let refs: Vec<&Shot> = shots.iter().collect();
    let singles: Vec<Option<FitResult>> = shots.iter().map(|s| fit_shot(s, &config).ok()).collect();
    let g = select_group("all", &refs, &config, &singles, &settings).unwrap();
    assert!(g.status.is_success(), "{}", g.message);
    let sel = g.members[0].selection.as_ref().unwrap();
    let table = sel
        .models
        .iter()
        .find(|m| m.step == Step::Table("Cmqs".into()))
        .expect("the table alternative was fitted");
    let best_polynomial = sel
        .models
        .iter()
        .filter(|m| m.step != Step::Table("Cmqs".into()))
        .filter_map(|m| m.criterion_value)
        .fold(f64::INFINITY, f64::min);
    println!(
        "twin campaign: table BIC {:?} (χ² {:?}), best polynomial {best_polynomial:.2}; chosen {:?}",
        table.criterion_value, table.chi2, sel.chosen
    );
    assert!(
        sel.chosen.iter().any(|k| k.starts_with("Cmqs@")),
        "{:?}",
        sel.chosen
    );
    assert!(
        !sel.chosen.iter().any(|k| k.starts_with("Cmqs.")),
        "{:?}",
        sel.chosen
    );
    assert!(g.coefficients.iter().any(|c| c.key == "Cmqs@a12"));
    assert!(table.criterion_value.unwrap() < best_polynomial);

    let cap = load_shot(&root().join("tests/data/reference/REF-CAP-01.toml")).unwrap();
    let fit = select_and_fit(&cap, &config, &settings).unwrap();
    let sel = fit.selection.as_ref().unwrap();
    let table = sel
        .models
        .iter()
        .find(|m| m.step == Step::Table("Cmqs".into()))
        .expect("the table alternative was fitted");
    println!(
        "REF-CAP-01: table BIC {:?} (χ² {:?}); chosen {:?}",
        table.criterion_value, table.chi2, sel.chosen
    );
    assert!(
        sel.chosen.contains(&"Cmqs.a2".to_string()),
        "{:?}",
        sel.chosen
    );
    assert!(
        !sel.chosen.iter().any(|k| k.contains('@')),
        "{:?}",
        sel.chosen
    );
    assert!(fit.tables.is_empty());
}

/// The selection of the test above over many campaigns: how often the table wins on the twin
/// (`RANGEFIT_TABLE_SEEDS`, default 20). Asserted: in at least 95 % of them.
#[test]
#[ignore = "minutes: run with --ignored --nocapture"]
fn selection_picks_the_table_in_most_twin_campaigns() {
    use rangefit::fit::studies::select::select_group;
    let seeds = seeds(20);
    let n = seeds.end - seeds.start;
    let (config, settings) = select_settings();
    let picks: Vec<bool> = seeds
        .into_par_iter()
        .map(|seed| {
            let dir = tempfile::tempdir().unwrap();
            let shots = fly(seed, dir.path(), ("S", 30_000), None);
            let refs: Vec<&Shot> = shots.iter().collect();
            let singles: Vec<Option<FitResult>> =
                shots.iter().map(|s| fit_shot(s, &config).ok()).collect();
            let g = select_group("all", &refs, &config, &singles, &settings).unwrap();
            let chosen = &g.members[0].selection.as_ref().unwrap().chosen;
            chosen.iter().any(|k| k.starts_with("Cmqs@"))
        })
        .collect();
    let wins = picks.iter().filter(|p| **p).count();
    println!("the table chosen in {wins} of {n} twin campaigns");
    assert!(wins as f64 >= 0.95 * n as f64);
}
