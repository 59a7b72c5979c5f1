//! Coefficient tables (issue 18): the fit configuration's `[tables]` (keys, validation), a table
//! as simulation truth, a twin fit of its knots, and knots the data do not reach.

mod common;

use common::root;
use rangefit::fit::config::{FitConfigFile, TermKey};
use rangefit::fit::result::FlagKind;
use rangefit::fit::{fit_shot, FitConfig, FitResult, FitStatus};
use rangefit::input::{load_shot, Shot};
use std::path::Path;

fn config(text: &str) -> Result<FitConfig, String> {
    let file: FitConfigFile = toml::from_str(text).map_err(|e| e.to_string())?;
    FitConfig::from_file(file, Path::new("fit.toml")).map_err(|e| e.to_string())
}

const STATIC_TERMS: &str = "mach_ref = 2.5\n[terms]\nCA = [\"a0\", \"a2\", \"m1\"]\nCN = [\"a1\"]\nCm = [\"a1\", \"a3\"]\n";

/// The twin shot `tests/data/tables/T-CAP.toml` simulated into a temporary folder.
fn twin_shot(dir: &Path) -> Shot {
    let w = common::simulate_spec_file(&root().join("tests/data/tables/T-CAP.toml"), dir);
    load_shot(&w.shot).unwrap()
}

fn knot<'a>(fit: &'a FitResult, key: &str) -> &'a rangefit::fit::result::CoefficientEstimate {
    fit.term(key)
        .unwrap_or_else(|| panic!("no {key} in the result"))
}

#[test]
fn bad_tables_are_refused_with_the_field() {
    let bad = |table: &str| config(&format!("{STATIC_TERMS}[tables.Cmqs]\n{table}\n")).unwrap_err();
    let cases = [
        ("alpha_deg = [0, 8, 4]", "tables.Cmqs.alpha_deg[2]"),
        ("alpha_deg = [0, 200]", "tables.Cmqs.alpha_deg[1]"),
        ("alpha_deg = [-2, 4]", "tables.Cmqs.alpha_deg[0]"),
        (
            "alpha_deg = [0, 4]\nmach = [3.0, 2.0]",
            "tables.Cmqs.mach[1]",
        ),
        (
            "alpha_deg = [0, 4, 8]\nvalues = [1.0, 2.0]",
            "tables.Cmqs.values: 2 values for 3 knots",
        ),
        (
            "alpha_deg = [0, 4]\ninterpolation = \"akima\"",
            "tables.Cmqs.interpolation",
        ),
    ];
    for (table, field) in cases {
        let e = bad(table);
        assert!(e.starts_with("fit.toml: "), "{e}");
        assert!(e.contains(field), "{table}: {e}");
    }
    let e = config(&format!("{STATIC_TERMS}[tables.Cxx]\nalpha_deg = [0, 4]\n")).unwrap_err();
    assert!(e.contains("tables.Cxx: unknown coefficient"), "{e}");
    // A power term the table spans is degenerate with it; a Mach term beside a table in α_t is not.
    let e = config(&format!(
        "{STATIC_TERMS}Cmqs = [\"a0\"]\n[tables.Cmqs]\nalpha_deg = [0, 4]\n"
    ))
    .unwrap_err();
    assert!(
        e.contains("terms.Cmqs: 'a0' is free beside [tables.Cmqs]"),
        "{e}"
    );
    config(&format!(
        "{STATIC_TERMS}Cmqs = [\"m1\"]\n[tables.Cmqs]\nalpha_deg = [0, 4]\n"
    ))
    .unwrap();
}

#[test]
fn knots_are_terms_with_stable_keys() {
    let c = config(&format!(
        "{STATIC_TERMS}[tables.Cmqs]\nalpha_deg = [0, 10, 22.5]\nmach = [2.0, 2.5]\n\
         [fixed]\n\"Cmqs@a22.5m2\" = -0.1\n[bounds]\n\"Cmqs@a0m2.5\" = [-1.0, 2.0]\n\
         [[constraint]]\nterms = {{ \"Cmqs@a10m2\" = 1.0 }}\nle = 0.0\n"
    ))
    .unwrap();
    let keys: Vec<String> = c
        .free
        .iter()
        .filter(|k| !k.is_power())
        .map(|k| k.key())
        .collect();
    assert_eq!(
        keys,
        [
            "Cmqs@a0m2",
            "Cmqs@a10m2",
            "Cmqs@a0m2.5",
            "Cmqs@a10m2.5",
            "Cmqs@a22.5m2.5"
        ]
    );
    assert_eq!(c.fixed.len(), 1);
    assert_eq!(c.fixed[0].0.key(), "Cmqs@a22.5m2");
    for k in &keys {
        assert_eq!(TermKey::parse(k).unwrap().key(), *k);
    }
    let e = config(&format!(
        "{STATIC_TERMS}[tables.Cmqs]\nalpha_deg = [0, 10]\n[fixed]\n\"Cmqs@a5\" = 0.1\n"
    ))
    .unwrap_err();
    assert!(
        e.contains("fixed.\"Cmqs@a5\": not a knot of [tables.Cmqs] (its knots: Cmqs@a0, Cmqs@a10)"),
        "{e}"
    );
    // A directional coefficient's table holds its 0° knot at 0; without [terms] the default set
    // leaves the tabled coefficient out.
    let c = config("[tables.Cm]\nalpha_deg = [0, 10, 20]\n").unwrap();
    assert!(c
        .free
        .iter()
        .all(|k| k.coefficient != rangefit::physics::Coefficient::Cm || !k.is_power()));
    assert_eq!(
        c.fixed.iter().map(|f| (f.0.key(), f.1)).collect::<Vec<_>>(),
        [("Cm@a0".to_string(), 0.0)]
    );
}

/// One twin (fixed seed): the table's knots inside the data are recovered within 3σ (a 0.3 %
/// two-sided chance per knot on a correct σ), the fit converges, and the result file's model
/// evaluates as the fit's.
#[test]
fn a_table_twin_recovers_its_knots() {
    let dir = tempfile::tempdir().unwrap();
    let shot = twin_shot(dir.path());
    // The configuration of the README's worked example.
    let cfg = FitConfig::load(&root().join("tests/data/tables/t-cap.fit.toml")).unwrap();
    let fit = fit_shot(&shot, &cfg).unwrap();
    assert_eq!(fit.status, FitStatus::Converged, "{}", fit.message);
    let truth = [0.72, 0.28, -0.22, -0.07, -0.07];
    for (a, t) in [0, 6, 12, 18, 30].iter().zip(truth) {
        let k = knot(&fit, &format!("Cmqs@a{a}"));
        assert_eq!(k.alpha_deg, Some(f64::from(*a)));
        if k.fixed {
            continue;
        }
        let s = k.sigma.unwrap();
        assert!(
            (k.value - t).abs() < 3.0 * s,
            "Cmqs@a{a}: {} ± {s}, truth {t}",
            k.value
        );
    }
    let text = serde_json::to_string(&fit).unwrap();
    let back: FitResult = serde_json::from_str(&text).unwrap();
    let (m0, m1) = (fit.aero_model(), back.aero_model());
    for a in [0.02, 0.1, 0.2, 0.3, 0.5] {
        let (v0, v1) = (m0.evaluate(a, 2.4), m1.evaluate(a, 2.4));
        assert_eq!(v0.v, v1.v);
    }
}

/// Stage 1 of a table fit is the polynomial fit's stage 1: the table's knots are held at 0 and its
/// linear stand-in (`Cmqs.a0`) is free, so the staged start sees the same problem as a fit whose
/// C_mqs is a0 + a2 + a4 (a2 and a4 held at 0 there). A knot's key has α-power 0, like `Cmqs.a0`;
/// when stage 1 took the knots for linear terms it fitted them beside the stand-in (a degenerate
/// sum, 22 parameters on the table's accurate Jacobian) and then dropped what they had found: on
/// this shot 7 iterations to χ² 1849.8 instead of 3 to 2122.6.
#[test]
fn stage_one_holds_the_table_and_fits_its_stand_in() {
    let dir = tempfile::tempdir().unwrap();
    let shot = twin_shot(dir.path());
    let poly = config(&format!("{STATIC_TERMS}Cmqs = [\"a0\", \"a2\", \"a4\"]\n")).unwrap();
    let table = config(&format!(
        "{STATIC_TERMS}[tables.Cmqs]\nalpha_deg = [0, 4, 8, 12, 16, 20, 25, 30]\ninterpolation = \"cubic\"\n"
    ))
    .unwrap();
    let (fp, ft) = (
        fit_shot(&shot, &poly).unwrap(),
        fit_shot(&shot, &table).unwrap(),
    );
    assert_eq!(ft.status, FitStatus::Converged, "{}", ft.message);
    let stage1 = |f: &FitResult| {
        let c = &f.start.candidates[f.start.winner];
        (c.chi2_stage1.unwrap(), c.iterations.unwrap())
    };
    let ((cp, ip), (ct, it)) = (stage1(&fp), stage1(&ft));
    // The same problem on the same (coarse-Jacobian) path: equal to rounding.
    assert!(
        (cp - ct).abs() <= 1e-9 * cp && ip == it,
        "stage 1: polynomial χ² {cp} in {ip} iterations, table χ² {ct} in {it}"
    );
}

/// A knot beyond the largest α_t of the data is held at its start and flagged, not fitted.
#[test]
fn a_knot_the_data_do_not_reach_is_held_and_flagged() {
    let dir = tempfile::tempdir().unwrap();
    let shot = twin_shot(dir.path());
    let cfg = config(&format!(
        "{STATIC_TERMS}[tables.Cmqs]\nalpha_deg = [0, 6, 12, 18, 30, 60]\ninterpolation = \"cubic\"\n"
    ))
    .unwrap();
    let fit = fit_shot(&shot, &cfg).unwrap();
    let k60 = knot(&fit, "Cmqs@a60");
    assert!(k60.fixed && k60.sigma.is_none(), "{k60:?}");
    assert!(!knot(&fit, "Cmqs@a12").fixed);
    let flag = fit
        .flags
        .iter()
        .find(|f| f.kind == FlagKind::NotIdentified)
        .expect("a not_identified flag");
    assert!(
        flag.message.contains("Cmqs@a60") && !flag.message.contains("Cmqs@a12"),
        "{}",
        flag.message
    );
}

/// The twin's truth is the bundled Genesis transcription (`tests/data/aero-tables/`) at Mach 2.5,
/// read at the twin's knots (linearly between the transcription's, flat beyond its last).
#[test]
fn the_twin_truth_is_the_genesis_table_at_its_knots() {
    let text =
        std::fs::read_to_string(root().join("tests/data/aero-tables/genesis-60deg-cmqs.csv"))
            .unwrap();
    let curve: Vec<(f64, f64)> = text
        .lines()
        .skip(1)
        .filter_map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.trim().parse().unwrap()).collect();
            (v[1] == 2.5).then_some((v[0], v[2]))
        })
        .collect();
    let at = |a: f64| -> f64 {
        let last = curve[curve.len() - 1];
        if a >= last.0 {
            return last.1;
        }
        let i = curve.iter().rposition(|p| p.0 <= a).unwrap();
        let ((a0, c0), (a1, c1)) = (curve[i], curve[i + 1]);
        c0 + (c1 - c0) * (a - a0) / (a1 - a0)
    };
    let spec =
        rangefit::simulate::synth::load_spec(&root().join("tests/data/tables/T-CAP.toml")).unwrap();
    let table = &spec.tables["Cmqs"];
    for (a, v) in table.alpha_deg.iter().zip(table.values.as_ref().unwrap()) {
        assert!(
            (at(*a) - v).abs() < 1e-12,
            "at {a}°: spec {v}, Genesis {}",
            at(*a)
        );
    }
}

/// `rangefit plan` with a table (issue 18): the predicted σ of each knot (and of the static terms)
/// at the twin's conditions within 10 % of the fit's CRB on the twin (the same bound at the
/// estimate instead of the truth, as `tests/plan.rs` checks for REF-CAP-01); a knot whose σ
/// exceeds its value is reported not identified.
#[test]
fn planned_knot_sigma_matches_the_twin_fit() {
    use rangefit::plan::{evaluate, load_plan};
    let plan = load_plan(&root().join("tests/data/tables/t-cap.plan.toml")).unwrap();
    let r = evaluate(&plan, &|_| {}).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let shot = twin_shot(dir.path());
    let cfg = FitConfig::load(&root().join("tests/data/tables/t-cap.fit.toml")).unwrap();
    let fit = fit_shot(&shot, &cfg).unwrap();
    assert_eq!(fit.status, FitStatus::Converged);
    let terms = &r.shots[0].terms;
    assert!(terms.iter().filter(|t| t.key.starts_with("Cmqs@")).count() == 5);
    for t in terms {
        let crb = knot(&fit, &t.key).sigma_crb.unwrap();
        let p = t.sigma_predicted.unwrap();
        println!("{:<9} predicted {p:.4e}  fit CRB {crb:.4e}", t.key);
        assert!((p / crb - 1.0).abs() < 0.10, "{}: {p} vs {crb}", t.key);
        assert_eq!(
            t.identified,
            p <= t.value.abs() && r.shots[0].condition < 1e10
        );
    }
    assert!(
        !terms
            .iter()
            .find(|t| t.key == "Cmqs@a0")
            .unwrap()
            .identified
    );
}

/// A campaign whose fits have a table writes `database-tables.csv`: each source's table on its own
/// knots, the value and σ of the whole coefficient there (here the knot itself: C_mqs has no other
/// term), a held knot without σ; a campaign without tables writes no such file.
#[test]
fn campaign_writes_the_tables_on_their_own_grid() {
    use rangefit::campaign::database::AeroDatabase;
    use rangefit::campaign::file::Campaign;
    use rangefit::campaign::outputs::write_outputs;
    use rangefit::campaign::run::{run_campaign, RunOptions, Silent};
    let dir = tempfile::tempdir().unwrap();
    let shot = common::simulate_spec_file(&root().join("tests/data/tables/T-CAP.toml"), dir.path());
    // The 5-knot table plus a 40° knot beyond every station: held and flagged.
    let cfg = dir.path().join("fit.toml");
    std::fs::write(
        &cfg,
        format!("{STATIC_TERMS}[tables.Cmqs]\nalpha_deg = [0, 6, 12, 18, 30, 40]\n"),
    )
    .unwrap();
    let path = dir.path().join("t.campaign.toml");
    std::fs::write(
        &path,
        format!(
            "name = \"tables\"\nshots = [\"{}\"]\nconfig = \"fit.toml\"\n",
            shot.shot.display()
        ),
    )
    .unwrap();
    let run = run_campaign(
        &Campaign::load(&path).unwrap(),
        RunOptions { jobs: 1 },
        &Silent,
    )
    .unwrap();
    let out = dir.path().join("out");
    let db = AeroDatabase::build(&run, &run.campaign.database);
    write_outputs(&run, &db, &out).unwrap();
    let text = std::fs::read_to_string(out.join("database-tables.csv")).unwrap();
    let fit = run.shots[0].fit.as_ref().unwrap();
    let rows: Vec<Vec<&str>> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    assert_eq!(rows.len(), 6, "{text}");
    for r in &rows {
        assert_eq!((r[0], r[1], r[2]), ("T-CAP", "shot", "Cmqs"));
        let c = knot(fit, r[3]);
        let v: f64 = r[6].parse().unwrap();
        assert!(
            (v - c.value).abs() <= 1e-12 * c.value.abs().max(1.0),
            "{r:?}"
        );
        match c.sigma.filter(|_| !c.fixed) {
            Some(s) => assert!(
                (r[7].parse::<f64>().unwrap() / s - 1.0).abs() < 1e-9,
                "{r:?}"
            ),
            None => assert_eq!(r[7], "", "{r:?}"),
        }
    }
    assert_eq!(rows[5][3], "Cmqs@a40");
    assert_eq!(rows[5][7], "");
    // Without a table: no file.
    std::fs::write(&cfg, format!("{STATIC_TERMS}Cmqs = [\"a0\"]\n")).unwrap();
    let run = run_campaign(
        &Campaign::load(&path).unwrap(),
        RunOptions { jobs: 1 },
        &Silent,
    )
    .unwrap();
    let out = dir.path().join("out2");
    let db = AeroDatabase::build(&run, &run.campaign.database);
    write_outputs(&run, &db, &out).unwrap();
    assert!(!out.join("database-tables.csv").exists());
}

/// The forced-oscillation inverse on a table grid (`analysis::stability::table_from_effective`):
/// from the planar effective damping of the twin's true table at amplitudes 2–28°, the knots come
/// back to rounding; with amplitudes only below 5° the 12–30° knots are not determined and the
/// inverse says so. `--compare` of the twin's fit against that true effective damping: every row
/// inside the data within 3σ.
#[test]
fn table_inverse_and_compare_work_on_a_table() {
    use rangefit::analysis::stability::compare::{compare, CompareRow};
    use rangefit::analysis::stability::result::StabilitySource;
    use rangefit::analysis::stability::{
        planar_table_weights, table_from_effective, EffectivePoint,
    };
    use rangefit::physics::table::TableFile;
    let spec =
        rangefit::simulate::synth::load_spec(&root().join("tests/data/tables/T-CAP.toml")).unwrap();
    let file: &TableFile = &spec.tables["Cmqs"];
    let grid = file.grid("Cmqs").unwrap();
    let truth = file.values.clone().unwrap();
    let eff = |a_deg: f64| -> f64 {
        planar_table_weights(&grid, a_deg.to_radians(), 2.5)
            .iter()
            .zip(&truth)
            .map(|(w, c)| w * c)
            .sum()
    };
    let points = |amps: &[f64]| -> Vec<EffectivePoint> {
        amps.iter()
            .map(|&a| EffectivePoint {
                mach: 2.5,
                amplitude_rad: a.to_radians(),
                cmqs_eff: eff(a),
                sigma: Some(0.01),
            })
            .collect()
    };
    let amps: Vec<f64> = (1..=14).map(|k| 2.0 * k as f64).collect();
    let inv = table_from_effective(&points(&amps), &grid).unwrap();
    for (v, t) in inv.values.iter().zip(&truth) {
        assert!((v - t).abs() < 1e-9, "{:?} vs {truth:?}", inv.values);
    }
    assert!(inv.rms < 1e-10);
    assert!(inv.covariance[(4, 4)].sqrt() > inv.covariance[(2, 2)].sqrt());
    assert!(table_from_effective(&points(&[1.0, 2.0, 3.0, 4.0, 5.0, 4.5]), &grid).is_err());

    let dir = tempfile::tempdir().unwrap();
    let shot = twin_shot(dir.path());
    let cfg = FitConfig::load(&root().join("tests/data/tables/t-cap.fit.toml")).unwrap();
    let fit = fit_shot(&shot, &cfg).unwrap();
    let src = StabilitySource::of_fit(&fit);
    let mach = 0.5 * (fit.mach_range[0] + fit.mach_range[1]);
    let rows: Vec<CompareRow> = [8.0, 15.0, 22.0]
        .iter()
        .map(|&a| CompareRow {
            mach,
            amplitude_deg: a,
            cmqs: eff(a),
            cmqs_sigma: None,
            source: "truth".into(),
            line: 0,
        })
        .collect();
    for r in compare(&src, &rows) {
        let z = r.difference_sigma.unwrap();
        println!(
            "A {:>4.1}°: fit {:+.3} ± {:.3}, truth {:+.3}, z {z:+.2}",
            r.amplitude_deg,
            r.cmqs_fit,
            r.cmqs_fit_sigma.unwrap(),
            r.cmqs_table
        );
        assert!(z.abs() < 3.0, "{r:?}");
    }
}

/// Monte Carlo σ of a table fit (issue 18: "everything downstream takes tables"): 16 replicas of
/// the twin refit with its table, every one converged, each knot's Monte Carlo σ within a factor
/// 1.6 of its statistical σ (16 replicas: a standard deviation's sampling error is 18 %, so the
/// band is 2.6 of those; these replicas give 0.86–1.31, 20 replicas of seed 0 gave 0.81–1.09).
#[test]
fn monte_carlo_takes_a_table() {
    use rangefit::fit::studies::monte_carlo::{monte_carlo, MonteCarloSettings};
    let dir = tempfile::tempdir().unwrap();
    let shot = twin_shot(dir.path());
    let cfg = FitConfig::load(&root().join("tests/data/tables/t-cap.fit.toml")).unwrap();
    let fit = fit_shot(&shot, &cfg).unwrap();
    let mc = monte_carlo(
        &shot,
        &cfg,
        &fit,
        MonteCarloSettings {
            n: 16,
            seed: 3,
            jobs: 2,
        },
        &|| {},
    )
    .unwrap();
    assert_eq!(mc.converged, 16);
    for t in mc.terms.iter().filter(|t| t.key.contains('@')) {
        let r = t.sigma_mc / t.sigma.unwrap();
        println!("{}: σ_mc / σ = {r:.2}", t.key);
        assert!((1.0 / 1.6..1.6).contains(&r), "{}: {r}", t.key);
    }
}
