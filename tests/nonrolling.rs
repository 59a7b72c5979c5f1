//! `regress_*`: the non-rolling-frame formulation of the equations of motion against the body-frame
//! one. Both integrate the same motion at the same local tolerance (1e-10), so their states at the
//! station times agree to the global error that tolerance implies; the step counts show why the
//! non-rolling frame exists (a spinner's steps no longer follow its roll rate).

mod common;
use common::truth::{load_truth, Truth};
use rangefit::physics::eom::{body_from_nonrolling, nonrolling_from_body};
use rangefit::physics::frames::{euler_from_quat, quat_from_euler, wrap_pi};
use rangefit::physics::{Atmosphere, BodyProperties, FlightContext, Formulation, StateVector};
use rangefit::simulate::spec::aero_from_file;
use rangefit::simulate::{crossings, propagate, FormulationChoice, IntegratorSettings};

/// Position agreement of the two formulations over a reference flight (≤ 300 m): each carries the
/// integrator's global error at tolerance 1e-10, ~1e-7 m against the independent reference
/// (`val_reference_model`), so they need agree no better than that; 1e-6 m leaves a decade for
/// other bodies. Measured: 8.3e-11 m (REF-CAP-01), 1.0e-11 m (REF-FIN-01), 7.4e-11 m (REF-SHL-01).
const POSITION_AGREEMENT_M: f64 = 1e-6;
/// Angle agreement (pitch, yaw and roll), rad: the global error at 1e-10 is ~1e-8 rad (~1e-6°).
/// Measured: 2.8e-11, 7.6e-11 and 1.8e-10 rad (the shell's roll after ~190 revolutions).
const ANGLE_AGREEMENT_RAD: f64 = 1e-6;
/// Agreement of the body rates (p, q, r) relative to the largest rate of the flight, as the
/// angles. Measured: 1.3e-10, 2.9e-10, 1.7e-11.
const RATE_AGREEMENT_REL: f64 = 1e-6;

/// Max differences (position m, angle rad, rate relative to the largest rate) between two
/// body-frame trajectories.
fn differences(a: &[StateVector<f64>], b: &[StateVector<f64>]) -> (f64, f64, f64) {
    let (mut dp, mut da, mut dr, mut rmax) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for (x, y) in a.iter().zip(b) {
        for i in 0..3 {
            dp = dp.max((x[i] - y[i]).abs());
        }
        let ex = euler_from_quat(&[x[6], x[7], x[8], x[9]]);
        let ey = euler_from_quat(&[y[6], y[7], y[8], y[9]]);
        for (u, v) in [(ex.0, ey.0), (ex.1, ey.1), (ex.2, ey.2)] {
            da = da.max(wrap_pi(u - v).abs());
        }
        for i in 10..13 {
            dr = dr.max((x[i] - y[i]).abs());
            rmax = rmax.max(y[i].abs());
        }
    }
    (dp, da, dr / rmax.max(1.0))
}

/// Both formulations over a body and reference case; returns the differences and step counts.
fn compare(body: &BodyProperties, truth: &Truth) -> ((f64, f64, f64), usize, usize, Formulation) {
    let c = &truth.case;
    let atm = Atmosphere::dry_air(c.atmosphere.pressure_pa, c.atmosphere.temperature_k);
    let ctx = FlightContext::new(body, &atm, 9.80665);
    let aero = aero_from_file(&c.aero, c.mach_ref).unwrap();
    let y0 = c.initial.state_vector();
    let times: Vec<f64> = truth.rows.iter().map(|r| r.t_s).collect();
    let auto = IntegratorSettings::default();
    let body_only = IntegratorSettings {
        formulation: FormulationChoice::Body,
        ..auto
    };
    let a = propagate(&ctx, &aero, c.initial.t_s, y0, &times, auto).unwrap();
    let b = propagate(&ctx, &aero, c.initial.t_s, y0, &times, body_only).unwrap();
    assert_eq!(b.record.formulation, Formulation::Body);
    (
        differences(&a.states, &b.states),
        a.record.len(),
        b.record.len(),
        a.record.formulation,
    )
}

#[test]
fn regress_nonrolling_matches_body_frame_on_reference_truths() {
    for id in ["REF-CAP-01", "REF-FIN-01", "REF-SHL-01"] {
        let (body, truth) = load_truth(id);
        let ((dp, da, dr), n_auto, n_body, form) = compare(&body, &truth);
        println!(
            "{id}: non-rolling {n_auto} steps, body frame {n_body} steps; max |Δpos| = {dp:.2e} m, \
             max |Δangle| = {da:.2e} rad, max |Δrate|/rate = {dr:.2e}"
        );
        assert_eq!(form, Formulation::NonRolling, "{id} is axisymmetric");
        assert!(
            dp < POSITION_AGREEMENT_M,
            "{id}: positions differ by {dp} m"
        );
        assert!(da < ANGLE_AGREEMENT_RAD, "{id}: angles differ by {da} rad");
        assert!(
            dr < RATE_AGREEMENT_REL,
            "{id}: rates differ by {dr} (relative)"
        );
    }
}

#[test]
fn regress_nonrolling_crossings_match_body_frame() {
    let (body, truth) = load_truth("REF-SHL-01");
    let c = &truth.case;
    let atm = Atmosphere::dry_air(c.atmosphere.pressure_pa, c.atmosphere.temperature_k);
    let ctx = FlightContext::new(&body, &atm, 9.80665);
    let aero = aero_from_file(&c.aero, c.mach_ref).unwrap();
    let xs: Vec<f64> = c.stations.iter().map(|s| s.x_m).collect();
    let run = |formulation| {
        let settings = IntegratorSettings {
            formulation,
            ..Default::default()
        };
        let y0 = c.initial.state_vector();
        crossings(&ctx, &aero, c.initial.t_s, y0, &xs, c.t_max_s, settings).unwrap()
    };
    let a = run(FormulationChoice::Automatic);
    let b = run(FormulationChoice::Body);
    // 1e-6 m of the position agreement at ~800 m/s.
    let dt = a
        .iter()
        .zip(&b)
        .map(|(x, y)| (x.0 - y.0).abs())
        .fold(0.0, f64::max);
    println!("REF-SHL-01 crossings: max |Δt| = {dt:.2e} s");
    assert!(dt < POSITION_AGREEMENT_M / 800.0);
    let sa: Vec<_> = a.iter().map(|x| x.1).collect();
    let sb: Vec<_> = b.iter().map(|x| x.1).collect();
    let (dp, da, _) = differences(&sa, &sb);
    assert!(
        dp < POSITION_AGREEMENT_M && da < ANGLE_AGREEMENT_RAD,
        "{dp} m, {da} rad"
    );
}

#[test]
fn regress_asymmetric_bodies_stay_in_the_body_frame() {
    let (body, truth) = load_truth("REF-SHL-01");
    let with_products = BodyProperties {
        products_kg_m2: [1e-7, -2e-7, 5e-8],
        ..body
    };
    let unequal = BodyProperties {
        izz_kg_m2: body.iyy_kg_m2 * 1.05,
        ..body
    };
    for (name, b) in [("products", with_products), ("I_zz ≠ I_yy", unequal)] {
        let ((dp, da, dr), n_auto, n_body, form) = compare(&b, &truth);
        println!("{name}: {n_auto} steps in the {form:?} formulation");
        assert_eq!(form, Formulation::Body, "{name}");
        // The same formulation and steps: the same numbers exactly.
        assert_eq!(n_auto, n_body);
        assert_eq!((dp, da, dr), (0.0, 0.0, 0.0), "{name}");
    }
    // Rounding-level asymmetry (a file's 15 digits) still counts as axisymmetric.
    let rounding = BodyProperties {
        izz_kg_m2: body.iyy_kg_m2 * (1.0 + 1e-14),
        ..body
    };
    let (_, _, _, form) = compare(&rounding, &truth);
    assert_eq!(form, Formulation::NonRolling);
}

#[test]
fn conversion_round_trip_and_roll() {
    let q = quat_from_euler(0.3f64, -0.1, 0.2);
    let y: StateVector<f64> = [
        1.0, 2.0, 3.0, 800.0, 1.0, -2.0, q[0], q[1], q[2], q[3], 900.0, 3.0, -4.0,
    ];
    // At φ = 0 the conversion is the identity, exactly.
    assert_eq!(body_from_nonrolling(&nonrolling_from_body(&y)), y);
    // Rolled by φ: the body's Euler roll moves by φ (pitch and yaw stay), the transverse rates
    // turn by −φ about x and keep their magnitude.
    let mut z = nonrolling_from_body(&y);
    let phi = 0.7;
    z[13] = phi;
    let b = body_from_nonrolling(&z);
    let (r0, p0, y0) = euler_from_quat(&[y[6], y[7], y[8], y[9]]);
    let (r1, p1, y1) = euler_from_quat(&[b[6], b[7], b[8], b[9]]);
    assert!((wrap_pi(r1 - r0 - phi)).abs() < 1e-14);
    assert!((p1 - p0).abs() < 1e-14 && (y1 - y0).abs() < 1e-14);
    assert!((b[11] - (3.0 * phi.cos() - 4.0 * phi.sin())).abs() < 1e-14);
    assert!((b[12] - (-3.0 * phi.sin() - 4.0 * phi.cos())).abs() < 1e-14);
}
