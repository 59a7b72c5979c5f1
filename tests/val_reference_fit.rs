//! `val_*`: fit the independent reference shots from their shot files alone and compare with truth.

mod common;
use common::root;

use rangefit::fit::{fit_shot, FitConfig, FitStatus};
use rangefit::input::load_shot;
use serde::Deserialize;
use std::collections::BTreeMap;

/// Every true term must lie within this many of its reported σ (the fit issue's acceptance).
const Z_MAX: f64 = 3.0;

#[derive(Deserialize)]
struct Case {
    aero: BTreeMap<String, Vec<[f64; 3]>>,
    mach_ref: f64,
}
#[derive(Deserialize)]
struct Truth {
    case: Case,
}

fn check(id: &str, cfg: &str) -> rangefit::fit::FitResult {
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
    // The log of the fit (stage 1, its continuation, stage 2): numbered 0, 1, 2, … without a gap
    // or a repeat, and `iterations` is its last number.
    let numbers: Vec<usize> = fit.history.iter().map(|h| h.iteration).collect();
    assert_eq!(
        numbers,
        (0..=fit.iterations).collect::<Vec<_>>(),
        "{id}: history numbering"
    );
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
    if let Some(st) = &fit.stability {
        print!("{}", {
            let mut s = String::new();
            rangefit::fit::result::summary::stability_text(&mut s, st);
            s
        });
    }
    fit
}

/// `S_g` of the fit against the value of the truth coefficients at the fit's mean Mach, speed and
/// spin (the same linear-theory formula, `physics::linear_theory`).
fn check_sg(id: &str, fit: &rangefit::fit::FitResult) {
    use rangefit::physics::linear_theory::{mccoy_terms, modes, LinearCoefficients, LinearFlight};
    let truth: Truth = serde_json::from_str(
        &std::fs::read_to_string(root().join(format!("tests/data/reference/{id}.truth.json")))
            .unwrap(),
    )
    .unwrap();
    let st = fit.stability.as_ref().expect("stability block");
    assert!(st.spinning, "{id} is a spinner");
    let sg = st.gyroscopic_sg.expect("S_g");
    let sigma = sg.sigma.expect("σ of S_g");
    let slope = |c: &str, a: f64| -> f64 {
        truth.case.aero.get(c).map_or(0.0, |ts| {
            ts.iter()
                .filter(|t| t[1] == a)
                .map(|t| t[0] * (st.mach - truth.case.mach_ref).powi(t[2] as i32))
                .sum()
        })
    };
    let ctx = fit.flight_context();
    let t = mccoy_terms(
        &LinearCoefficients {
            ca: slope("CA", 0.0),
            cna: slope("CN", 1.0),
            cma: slope("Cm", 1.0),
            cmqs: slope("Cmqs", 0.0),
            cnpa: slope("Cnp", 1.0),
        },
        &LinearFlight {
            density_kg_m3: ctx.density_kg_m3,
            area_m2: ctx.area_m2,
            diameter_m: ctx.diameter_m,
            mass_kg: ctx.mass_kg,
            ixx_kg_m2: ctx.inertia[0][0],
            iyy_kg_m2: ctx.inertia[1][1],
            speed_m_s: st.speed_m_s,
            spin_rad_s: st.spin_rad_s,
        },
    );
    let sg_true = modes(&t).gyroscopic_sg;
    let z = (sg.value - sg_true) / sigma;
    println!(
        "{id}: S_g fit {:.4} ± {sigma:.4}, from truth {sg_true:.4}, z = {z:+.2}",
        sg.value
    );
    assert!(z.abs() < Z_MAX, "{id}: S_g z = {z:.2}");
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
    let fit = check("REF-SHL-01", "ref-shl-01.fit.toml");
    check_sg("REF-SHL-01", &fit);
    // The stability block survives the JSON round trip, and a file without it (older versions)
    // still reads.
    let json = serde_json::to_value(&fit).unwrap();
    let back: rangefit::fit::FitResult = serde_json::from_value(json.clone()).unwrap();
    assert_eq!(back.stability, fit.stability);
    let mut old = json;
    old.as_object_mut().unwrap().remove("stability");
    let back: rangefit::fit::FitResult = serde_json::from_value(old).unwrap();
    assert!(back.stability.is_none());
}
