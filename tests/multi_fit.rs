//! Multiple fit: shots sharing aero terms pin down a nonlinear damping term better than any one.

mod common;
use common::root;

use rangefit::fit::{fit_group, fit_shot, FitConfig, FitStatus};
use rangefit::input::load_shot;
use rangefit::simulate::synth::{load_spec, resolve_facility, simulate_shot};
use rangefit::simulate::write::write_shot;

/// Truth must lie within this many reported σ (the campaign issue's acceptance).
const Z_MAX: f64 = 3.0;
const TRUE_CMQS_A2: f64 = -8.0;

#[test]
fn group_fit_pins_nonlinear_damping() {
    let dir = tempfile::tempdir().unwrap();
    let base = load_spec(&root().join("ranges/examples/specs/EX-CAP-01.toml")).unwrap();
    let facility = resolve_facility(&base).unwrap();
    let mut shots = vec![];
    // Three amplitudes and speeds: the α_t² damping term is separated by the spread in α_t.
    for (k, (pitch, yaw, vx)) in [(2.0, 1.0, 900.0), (6.0, 3.0, 960.0), (10.0, -4.0, 1020.0)]
        .iter()
        .enumerate()
    {
        let mut spec = base.clone();
        spec.id = format!("GRP-{k}");
        spec.seed = 600 + k as u64;
        spec.initial.pitch_deg = *pitch;
        spec.initial.yaw_deg = *yaw;
        spec.initial.vx_m_s = *vx;
        spec.missing.clear();
        let syn = simulate_shot(&spec, &facility).unwrap();
        let written = write_shot(&syn, &spec, &facility, dir.path()).unwrap();
        shots.push(load_shot(&written.shot).unwrap());
    }
    let config = FitConfig::load(&root().join("tests/data/ref-cap-01.fit.toml")).unwrap();
    let singles: Vec<_> = shots
        .iter()
        .map(|s| fit_shot(s, &config).unwrap())
        .collect();
    let mut single_sigmas = vec![];
    for f in &singles {
        let t = f.term("Cmqs.a2").unwrap();
        println!(
            "{}: {:?} Cmqs.a2 = {:.3} ± {:?}",
            f.shot, f.status, t.value, t.sigma
        );
        single_sigmas.push(t.sigma.unwrap_or(f64::INFINITY));
    }
    let refs: Vec<_> = shots.iter().collect();
    let singles_opt: Vec<_> = singles.into_iter().map(Some).collect();
    let g = fit_group("all", &refs, &config, &singles_opt).unwrap();
    let t = g.term_estimate("Cmqs.a2").unwrap();
    let s = t.sigma.unwrap();
    let z = (t.value - TRUE_CMQS_A2) / s;
    println!(
        "group: {:?} χ²_ν = {:.3}, Cmqs.a2 = {:.3} ± {s:.3} (z = {z:+.2}), {} iterations, {:.2} s",
        g.status, g.reduced_chi2, t.value, g.iterations, g.elapsed_s
    );
    for c in &g.coefficients {
        println!("  {:10} {:>10.4} ± {:?}", c.key, c.value, c.sigma);
    }
    for m in &g.members {
        println!(
            "  {} rms {:?} mach {:?} alpha {:?}",
            m.shot, m.residual_rms, m.mach_range, m.alpha_t_range_deg
        );
    }
    assert_eq!(g.status, FitStatus::Converged, "{}", g.message);
    assert!(z.abs() < Z_MAX, "z = {z}");
    let best_single = single_sigmas.iter().cloned().fold(f64::INFINITY, f64::min);
    assert!(
        s < best_single,
        "group σ {s} not below the best single σ {best_single}"
    );
    assert_eq!(g.members.len(), 3);
}
