//! Coloured residuals, Monte Carlo σ and model selection on the reference capsule (short tests of
//! the default suite; the seeded calibrations are in `tests/calibration_extras.rs`).

use rangefit::fit::build::at_solution::at_solution;
use rangefit::fit::config::TermKey;
use rangefit::fit::studies::monte_carlo::{monte_carlo, replica, MonteCarloSettings};
use rangefit::fit::studies::select::{load_config, select_and_fit, Criterion, SelectSettings};
use rangefit::fit::studies::whiteness::{annotate, chi2_sf, ljung_box};
use rangefit::fit::{fit_shot, FitConfig, FitResult};
use rangefit::input::{load_shot, Shot};
use std::path::PathBuf;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn cap() -> Shot {
    load_shot(&root().join("tests/data/reference/REF-CAP-01.toml")).unwrap()
}

fn cap_config() -> FitConfig {
    FitConfig::load(&root().join("tests/data/ref-cap-01.fit.toml")).unwrap()
}

fn fit_annotated(shot: &Shot, config: &FitConfig) -> FitResult {
    let mut fit = fit_shot(shot, config).unwrap();
    let sol = at_solution(shot, config, &fit).unwrap();
    annotate(&mut fit, &sol);
    fit
}

/// χ² upper-tail probabilities against tables (Abramowitz & Stegun, Table 26.8): the 95 % points
/// of χ²(1), χ²(4), χ²(10) are 3.841, 9.488, 18.307; 99 % of χ²(9) is 21.666. The tables carry
/// 4 significant digits, hence 2e-4.
#[test]
fn chi2_tail_matches_tables() {
    for (x, k, p) in [
        (3.841, 1, 0.05),
        (9.488, 4, 0.05),
        (18.307, 10, 0.05),
        (21.666, 9, 0.01),
    ] {
        let v = chi2_sf(x, k);
        assert!((v - p).abs() < 2e-4, "χ²({k}) ≥ {x}: {v}");
    }
    // Exact: P(χ²(2) ≥ x) = e^{−x/2}.
    assert!((chi2_sf(3.0, 2) - (-1.5f64).exp()).abs() < 1e-13);
}

/// An alternating sequence has ρ₁ = −1 (to O(1/n)) and a large Q; a constant has Q = 0.
#[test]
fn ljung_box_closed_forms() {
    let alt: Vec<f64> = (0..50)
        .map(|i| if i % 2 == 0 { 1.0 } else { -1.0 })
        .collect();
    let (q, rho1) = ljung_box(&alt, 5);
    assert!(rho1 < -0.95, "{rho1}");
    assert!(q > 100.0, "{q}");
    assert_eq!(ljung_box(&[2.0; 20], 3).0, 0.0);
}

/// The correct model of REF-CAP-01 leaves white residuals and no flag; the classical linear model
/// (no nonlinear, no Mach term) misfits systematically: the flag fires, names a remedy, and every
/// term's `sigma_colored` exceeds its `sigma`.
#[test]
fn whiteness_flags_a_too_simple_model() {
    let shot = cap();
    let good = fit_annotated(&shot, &cap_config());
    let w = good.whiteness.as_ref().unwrap();
    assert!(w.white, "{w:?}");
    assert!(!good
        .flags
        .iter()
        .any(|f| f.kind == rangefit::fit::FlagKind::ColoredResiduals));
    assert!(good.coefficients.iter().all(|c| c.sigma_colored.is_some()));

    let simple = fit_annotated(&shot, &FitConfig::default());
    assert!(!simple.whiteness.as_ref().unwrap().white);
    let flag = simple
        .flags
        .iter()
        .find(|f| f.kind == rangefit::fit::FlagKind::ColoredResiduals)
        .expect("flag");
    assert!(flag.message.contains("--select"), "{}", flag.message);
    for c in &simple.coefficients {
        assert!(
            c.sigma_colored.unwrap() > c.sigma.unwrap(),
            "{}: {:?} vs {:?}",
            c.key,
            c.sigma_colored,
            c.sigma
        );
    }
}

/// The new blocks are optional: a result without them serialises without their keys and a JSON
/// written before they existed (keys absent) still loads.
#[test]
fn old_fit_json_still_loads() {
    let fit = fit_shot(&cap(), &cap_config()).unwrap();
    let text = serde_json::to_string(&fit).unwrap();
    for key in ["whiteness", "selection", "monte_carlo", "sigma_colored"] {
        assert!(!text.contains(key), "{key} serialised when absent");
    }
    let back: FitResult = serde_json::from_str(&text).unwrap();
    assert_eq!(back.coefficients.len(), fit.coefficients.len());
    assert!(back.monte_carlo.is_none() && back.whiteness.is_none());
}

/// Monte Carlo: replicas keep the shot's cells, are reproducible per (seed, k), and the block does
/// not depend on the number of threads.
#[test]
fn monte_carlo_is_deterministic_whatever_the_threads() {
    let shot = cap();
    let config = cap_config();
    let fit = fit_shot(&shot, &config).unwrap();
    let a = replica(&shot, &fit, 7, 3).unwrap();
    let b = replica(&shot, &fit, 7, 3).unwrap();
    let c = replica(&shot, &fit, 7, 4).unwrap();
    for ((oa, ob), (oc, o)) in a
        .observations
        .iter()
        .zip(&b.observations)
        .zip(c.observations.iter().zip(&shot.observations))
    {
        assert_eq!(oa.values, ob.values);
        for i in 0..6 {
            assert_eq!(oa.values[i].is_some(), o.values[i].is_some());
        }
        assert_ne!(oa.values[0], oc.values[0]);
    }
    let run = |jobs| {
        let mut m = monte_carlo(
            &shot,
            &config,
            &fit,
            MonteCarloSettings {
                n: 4,
                seed: 5,
                jobs,
            },
            &|| {},
        )
        .unwrap();
        m.elapsed_s = 0.0;
        m
    };
    let one = run(1);
    assert_eq!(one.converged, 4);
    assert_eq!(one, run(2));
}

/// Selection on REF-CAP-01 from the linear-plus-drag model: the nonlinear static and damping terms
/// of the truth enter, the spurious candidates do not; the final fit is the chosen model.
#[test]
fn selection_finds_the_reference_structure() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("select.toml");
    std::fs::write(
        &path,
        "mach_ref = 2.5\n[terms]\nCA = [\"a0\", \"a2\", \"m1\"]\nCN = [\"a1\"]\nCm = [\"a1\"]\nCmqs = [\"a0\"]\n\
         [select]\ncandidates = { Cm = [\"a3\", \"a5\"], Cmqs = [\"a2\", \"a4\", \"m1\"], CA = [\"a4\"] }\n",
    )
    .unwrap();
    let (config, select) = load_config(&path).unwrap();
    let select = select.unwrap();
    assert_eq!(select.criterion, Criterion::Bic);
    let fit = select_and_fit(&cap(), &config, &select).unwrap();
    let sel = fit.selection.as_ref().unwrap();
    let mut chosen = sel.chosen.clone();
    chosen.sort();
    assert_eq!(
        chosen,
        ["CA.a0", "CA.a2", "CA.m1", "CN.a1", "Cm.a1", "Cm.a3", "Cmqs.a0", "Cmqs.a2"]
    );
    assert!(fit.term("Cm.a3").is_some() && fit.term("Cm.a5").is_none());
    assert!(sel.models.len() >= 8);
    // The block survives a JSON round trip (non-finite values are written as null).
    let back: FitResult = serde_json::from_str(&serde_json::to_string(&fit).unwrap()).unwrap();
    assert_eq!(back.selection.as_ref(), Some(sel));
    // PSE ranks the same data; it penalises less (≈ Δχ² 2 per term), so it keeps at least these.
    let pse = SelectSettings::new(select.candidates.clone(), Criterion::Pse);
    let fit = select_and_fit(&cap(), &config, &pse).unwrap();
    let chosen = &fit.selection.as_ref().unwrap().chosen;
    assert!(chosen.contains(&"Cm.a3".to_string()) && chosen.contains(&"Cmqs.a2".to_string()));
    let _ = TermKey::parse("Cm.a3").unwrap();
}

/// Bad `[select]` tables name the file and the field.
#[test]
fn select_config_errors_name_the_field() {
    let dir = tempfile::tempdir().unwrap();
    for (body, expect) in [
        (
            "[select]\ncandidates = { Cx = [\"a3\"] }\n",
            "select.candidates: unknown coefficient 'Cx'",
        ),
        (
            "[select]\ncandidates = { Cm = [\"b3\"] }\n",
            "select.candidates.Cm: 'b3' is not an exponent key",
        ),
        (
            "[select]\ncandidates = { Cm = [\"a1\"] }\n",
            "already in [terms]",
        ),
        ("[select]\ncandidates = {}\n", "no candidate term"),
        (
            "[select.tables.Cmqs]\nalpha_deg = [0, 10, 5]\n",
            "select.tables.Cmqs.alpha_deg[2]: knots must increase",
        ),
        (
            "[select.tables.Cmqs]\nalpha_deg = [0, 10]\ninterpolation = \"spline\"\n",
            "select.tables.Cmqs.interpolation: 'spline' is not one of",
        ),
        (
            "[select.tables.Cmqs]\nalpha_deg = [0, 10]\nvalues = [1.0]\n",
            "select.tables.Cmqs.values: 1 values for 2 knots",
        ),
        (
            "[tables.Cmqs]\nalpha_deg = [0, 10]\n[select.tables.Cmqs]\nalpha_deg = [0, 5, 10]\n",
            "select.tables.Cmqs: the configuration already has a Cmqs table",
        ),
        (
            "[select]\ncriterion = \"aic\"\ncandidates = { Cm = [\"a3\"] }\n",
            "select:",
        ),
    ] {
        let path = dir.path().join("bad.toml");
        std::fs::write(
            &path,
            format!("[terms]\nCm = [\"a1\"]\nCA = [\"a0\"]\n{body}"),
        )
        .unwrap();
        let e = load_config(&path).unwrap_err().to_string();
        assert!(e.contains("bad.toml") && e.contains(expect), "{e}");
    }
}

/// `[select]` in a campaign file applies to its group fits: the chosen terms and the table are on
/// each member of the group result.
#[test]
fn campaign_select_applies_to_group_fits() {
    use rangefit::campaign::file::Campaign;
    use rangefit::campaign::run::{run_campaign, RunOptions, Silent};
    let dir = tempfile::tempdir().unwrap();
    let camp = root().join("ranges/campaign");
    let path = dir.path().join("sel.campaign.toml");
    std::fs::write(
        &path,
        format!(
            "name = \"select\"\nshots = [\"{0}/shots/C-10.toml\", \"{0}/shots/C-12.toml\"]\nconfig = \"{0}/fit.toml\"\n\
             [[group]]\nname = \"pair\"\nshots = [\"C-10\", \"C-12\"]\n[select]\ncandidates = {{ Cmqs = [\"a4\"] }}\n",
            camp.display()
        ),
    )
    .unwrap();
    let campaign = Campaign::load(&path).unwrap();
    assert!(campaign.select.is_some());
    let run = run_campaign(&campaign, RunOptions { jobs: 2 }, &Silent).unwrap();
    let g = run.groups[0].result.as_ref().expect("group fitted");
    let sel = g.members[0].selection.as_ref().expect("selection block");
    assert_eq!(sel.candidates, ["Cmqs.a4"]);
    assert!(sel.models.len() >= 2);
    assert_eq!(
        g.coefficients.iter().filter(|c| !c.fixed).count(),
        sel.chosen.len()
    );
}

/// `rangefit fit --select` without a `[select]` table is a clear error (exit 2 from anyhow).
#[test]
fn cli_select_needs_a_select_table() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_rangefit"))
        .args(["fit", "--select", "--config"])
        .arg(root().join("tests/data/ref-cap-01.fit.toml"))
        .arg(root().join("tests/data/reference/REF-CAP-01.toml"))
        .arg("--out")
        .arg(std::env::temp_dir())
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--select needs a fit configuration with a [select] table"),
        "{err}"
    );
}
