//! `val_*` stability: from fits of shots written by an independent implementation (REF-CAP-01) and
//! of the bundled campaign's shots, the limit cycle and the effective damping lie within 3σ of the
//! values computed from the truth; a group fit gives smaller σ than any of its single shots.

use rangefit::analysis::coefficients::FittedCoefficients;
use rangefit::analysis::stability::result::StabilitySource;
use rangefit::analysis::stability::StabilityModel;
use rangefit::fit::result::group::Uncertainty;
use rangefit::fit::result::{CoefficientEstimate, Correlation};
use rangefit::fit::{fit_group, fit_shot, FitConfig, FitStatus};
use rangefit::input::load_shot;
use rangefit::physics::Coefficient;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Truth within this many reported σ (the acceptance).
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

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The truth's model with the fit's body and air (the truth's own: same shot).
fn truth_model(path: &Path, fitted: &StabilityModel) -> StabilityModel {
    let t: Truth = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let terms: Vec<CoefficientEstimate> = t
        .case
        .aero
        .iter()
        .flat_map(|(c, list)| {
            let coef = Coefficient::from_key(c).unwrap();
            list.iter().map(move |[v, a, b]| CoefficientEstimate {
                name: String::new(),
                key: String::new(),
                coefficient: coef,
                alpha_power: *a as u32,
                mach_power: *b as u32,
                alpha_form: Default::default(),
                alpha_deg: None,
                mach: None,
                value: *v,
                sigma: None,
                sigma_crb: None,
                ci95: None,
                fixed: true,
                at_bound: false,
                sigma_colored: None,
                sigma_data: None,
            })
        })
        .collect();
    StabilityModel {
        coefficients: FittedCoefficients::new(t.case.mach_ref, &terms, &Correlation::default()),
        ..fitted.clone()
    }
}

/// z-scores of the stable limit cycle and of `C_mqs,eff` at 5° and 10° at `mach`; and the σ's.
fn scores(fit: &StabilityModel, truth: &StabilityModel, mach: f64) -> ([f64; 3], [f64; 3]) {
    let lf = fit.limit_cycles(mach);
    let lt = truth.limit_cycles(mach);
    let (lf, lt) = (
        lf.iter()
            .find(|l| l.stable)
            .expect("a stable limit cycle in the fit"),
        lt.iter()
            .find(|l| l.stable)
            .expect("a stable limit cycle in the truth"),
    );
    let s_lc = lf.sigma_rad.unwrap();
    let mut z = [(lf.amplitude_rad - lt.amplitude_rad) / s_lc, 0.0, 0.0];
    let mut s = [s_lc.to_degrees(), 0.0, 0.0];
    for (k, a) in [5.0f64, 10.0].iter().enumerate() {
        let e = fit.cmqs_planar(a.to_radians(), mach);
        let t = truth.cmqs_planar(a.to_radians(), mach).value;
        z[k + 1] = (e.value - t) / e.sigma.unwrap();
        s[k + 1] = e.sigma.unwrap();
    }
    println!(
        "  M = {mach:.3}: A* fit {:.2}° ± {:.2}° truth {:.2}° (z = {:+.2}); C_mqs,eff(5°) z = {:+.2}, (10°) z = {:+.2}",
        lf.amplitude_rad.to_degrees(),
        s[0],
        lt.amplitude_rad.to_degrees(),
        z[0],
        z[1],
        z[2]
    );
    (z, s)
}

#[test]
fn val_reference_capsule_limit_cycle_and_damping_within_3_sigma() {
    let shot = load_shot(&root().join("tests/data/reference/REF-CAP-01.toml")).unwrap();
    let config = FitConfig::load(&root().join("tests/data/ref-cap-01.fit.toml")).unwrap();
    let fit = fit_shot(&shot, &config).unwrap();
    assert_eq!(fit.status, FitStatus::Converged);
    let src = StabilitySource::of_fit(&fit);
    let truth = truth_model(
        &root().join("tests/data/reference/REF-CAP-01.truth.json"),
        &src.model,
    );
    println!(
        "REF-CAP-01 (Mach {:.2}–{:.2}):",
        fit.mach_range[0], fit.mach_range[1]
    );
    for mach in [
        fit.mach_range[0],
        0.5 * (fit.mach_range[0] + fit.mach_range[1]),
        fit.mach_range[1],
    ] {
        let (z, _) = scores(&src.model, &truth, mach);
        for v in z {
            assert!(v.abs() < Z_MAX, "z = {v}");
        }
    }
}

#[test]
fn val_group_fit_narrows_the_stability_sigma() {
    let dir = root().join("ranges/campaign/shots");
    let config = FitConfig::load(&root().join("ranges/campaign/fit.toml")).unwrap();
    let ids = ["C-02", "C-04", "C-06"];
    let shots: Vec<_> = ids
        .iter()
        .map(|id| load_shot(&dir.join(format!("{id}.toml"))).unwrap())
        .collect();
    let singles: Vec<_> = shots
        .iter()
        .map(|s| fit_shot(s, &config).unwrap())
        .collect();
    let refs: Vec<_> = shots.iter().collect();
    let opts: Vec<_> = singles.iter().cloned().map(Some).collect();
    let group = fit_group("M2 large amplitude", &refs, &config, &opts).unwrap();
    assert_eq!(group.status, FitStatus::Converged, "{}", group.message);
    // The narrowing is the joint fit's statistical σ's; the total σ's (with the shot-to-shot
    // scatter the members show) must still hold the truth.
    let g = StabilitySource::of_group(&group, Uncertainty::Statistical).unwrap();
    let total = StabilitySource::of_group(&group, Uncertainty::Total).unwrap();
    // A Mach inside every shot's range and the group's.
    let lo = singles
        .iter()
        .map(|f| f.mach_range[0])
        .fold(group.mach_range[0], f64::max);
    let hi = singles
        .iter()
        .map(|f| f.mach_range[1])
        .fold(group.mach_range[1], f64::min);
    let mach = if lo <= hi {
        0.5 * (lo + hi)
    } else {
        0.5 * (group.mach_range[0] + group.mach_range[1])
    };
    println!("group {} at M = {mach:.3}:", group.name);
    let truth = truth_model(&dir.join("C-02.truth.json"), &g.model);
    let (zg, sg) = scores(&g.model, &truth, mach);
    for v in zg {
        assert!(v.abs() < Z_MAX, "group z = {v}");
    }
    let (zt, _) = scores(&total.model, &truth, mach);
    for v in zt {
        assert!(v.abs() < Z_MAX, "group z (total σ) = {v}");
    }
    for (id, f) in ids.iter().zip(&singles) {
        println!(
            " single {id} ({:?}, α_t {:.1}–{:.1}°):",
            f.status, f.alpha_t_range_deg[0], f.alpha_t_range_deg[1]
        );
        let s = StabilitySource::of_fit(f);
        let truth = truth_model(&dir.join(format!("{id}.truth.json")), &s.model);
        let (_, ss) = scores(&s.model, &truth, mach);
        for k in 0..3 {
            assert!(
                sg[k] < ss[k],
                "quantity {k}: group σ {} vs {id} σ {}",
                sg[k],
                ss[k]
            );
        }
    }
}
