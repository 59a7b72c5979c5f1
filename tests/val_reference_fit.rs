//! `val_*`: fit the independent reference shots from their shot files alone and compare with truth.

use rangefit::fit::{fit_shot, FitConfig, FitStatus};
use rangefit::input::load_shot;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::PathBuf;

/// Every true term must lie within this many of its reported σ (the fit issue's acceptance).
const Z_MAX: f64 = 3.0;

#[derive(Deserialize)]
struct Case {
    aero: BTreeMap<String, Vec<[f64; 3]>>,
}
#[derive(Deserialize)]
struct Truth {
    case: Case,
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn check(id: &str, cfg: &str) {
    let shot = load_shot(&root().join(format!("tests/data/reference/{id}.toml"))).unwrap();
    let config = FitConfig::load(&root().join(format!("tests/data/{cfg}"))).unwrap();
    let fit = fit_shot(&shot, &config).unwrap();
    let truth: Truth = serde_json::from_str(
        &std::fs::read_to_string(root().join(format!("tests/data/reference/{id}.truth.json")))
            .unwrap(),
    )
    .unwrap();
    println!(
        "{id}: status {:?}, {} iterations, χ²_ν = {:.3}, {:.3} s, start {:?}",
        fit.status, fit.iterations, fit.reduced_chi2, fit.elapsed_s, fit.start.candidates
    );
    for f in &fit.flags {
        println!("  flag {}: {}", f.kind, f.message);
    }
    assert_eq!(fit.status, FitStatus::Converged, "{}", fit.message);
    let mut worst: f64 = 0.0;
    for (coef, terms) in &truth.case.aero {
        for [v, a, b] in terms {
            let key = format!(
                "{coef}.{}",
                rangefit::physics::aero::exponent_key(*a as u32, *b as u32)
            );
            let est = fit
                .term(&key)
                .unwrap_or_else(|| panic!("{key} not in the fit"));
            if est.fixed {
                println!("  {key:10} true {v:>10.4}  held at {:>10.4}", est.value);
                continue;
            }
            let s = est.sigma.expect("free term has a σ");
            let z = (est.value - v) / s;
            println!(
                "  {key:10} true {v:>10.4}  fit {:>10.4} ± {s:<8.4}  z = {z:+.2}",
                est.value
            );
            worst = worst.max(z.abs());
        }
    }
    assert!(worst < Z_MAX, "{id}: worst |z| = {worst:.2}");
}

#[test]
fn val_reference_fit_capsule() {
    check("REF-CAP-01", "ref-cap-01.fit.toml");
}

#[test]
fn val_reference_fit_finner() {
    check("REF-FIN-01", "ref-fin-01.fit.toml");
}

#[test]
fn val_reference_fit_shell() {
    check("REF-SHL-01", "ref-shl-01.fit.toml");
}
