//! `val_*`: comparison with an independent implementation (tests/data/reference, SciPy DOP853 at
//! rtol = atol = 1e-12). Simulating each reference `case` must reproduce its noise-free rows.

use rangefit::physics::frames::{euler_from_quat, wrap_pi};
mod common;
use common::truth::load_truth;
use rangefit::physics::{Atmosphere, FlightContext};
use rangefit::simulate::spec::aero_from_file;
use rangefit::simulate::{crossings, propagate, IntegratorSettings};

/// Position agreement required by the foundation issue: 1e-5 m (noise is 5e-4 m).
const POSITION_TOL_M: f64 = 1e-5;
/// Angle agreement required by the foundation issue: 1e-4 deg (noise is 0.1–0.15 deg).
const ANGLE_TOL_DEG: f64 = 1e-4;
/// Station crossing times: 1e-5 m at ~900 m/s is ~1e-8 s.
const TIME_TOL_S: f64 = 1e-8;

fn check(id: &str) {
    let (body, truth) = load_truth(id);
    let c = &truth.case;
    let atm = Atmosphere::dry_air(c.atmosphere.pressure_pa, c.atmosphere.temperature_k);
    let ctx = FlightContext::new(&body, &atm, 9.80665);
    assert!((ctx.density_kg_m3 - truth.rho).abs() < 1e-12 * truth.rho);
    assert!((ctx.speed_of_sound_m_s - truth.speed_of_sound).abs() < 1e-9);
    let aero = aero_from_file(&c.aero, c.mach_ref).unwrap();
    let y0 = c.initial.state_vector();
    let times: Vec<f64> = truth.rows.iter().map(|r| r.t_s).collect();
    let prop = propagate(
        &ctx,
        &aero,
        c.initial.t_s,
        y0,
        &times,
        IntegratorSettings::default(),
    )
    .unwrap();
    let (mut dp, mut da) = (0.0f64, 0.0f64);
    for (row, y) in truth.rows.iter().zip(&prop.states) {
        let (roll, pitch, yaw) = euler_from_quat(&[y[6], y[7], y[8], y[9]]);
        for (a, b) in [(y[0], row.x_m), (y[1], row.y_m), (y[2], row.z_m)] {
            dp = dp.max((a - b).abs());
        }
        for (a, b) in [
            (pitch, row.pitch_deg),
            (yaw, row.yaw_deg),
            (roll, row.roll_deg),
        ] {
            da = da.max(wrap_pi(a - b.to_radians()).abs().to_degrees());
        }
        let speed = (y[3] * y[3] + y[4] * y[4] + y[5] * y[5]).sqrt();
        assert!((speed / ctx.speed_of_sound_m_s - row.mach).abs() < 1e-7);
    }
    println!(
        "{id}: {} steps; max |Δpos| = {dp:.3e} m, max |Δangle| = {da:.3e} deg",
        prop.record.len()
    );
    assert!(dp < POSITION_TOL_M, "{id}: position differs by {dp} m");
    assert!(da < ANGLE_TOL_DEG, "{id}: angle differs by {da} deg");

    // The rows' times are the station crossing times: locate them ourselves.
    let xs: Vec<f64> = c.stations.iter().map(|s| s.x_m).collect();
    let cr = crossings(
        &ctx,
        &aero,
        c.initial.t_s,
        y0,
        &xs,
        c.t_max_s,
        IntegratorSettings::default(),
    )
    .unwrap();
    let mut dt = 0.0f64;
    for ((t, _), row) in cr.iter().zip(&truth.rows) {
        dt = dt.max((t - row.t_s).abs());
    }
    println!("{id}: max |Δt_crossing| = {dt:.3e} s");
    assert!(dt < TIME_TOL_S, "{id}: crossing time differs by {dt} s");
}

#[test]
fn val_reference_model_capsule() {
    check("REF-CAP-01");
}

#[test]
fn val_reference_model_finner() {
    check("REF-FIN-01");
}

#[test]
fn val_reference_model_shell() {
    check("REF-SHL-01");
}
