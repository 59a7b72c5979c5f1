//! Property tests of the equations of motion and the integrator: dual numbers against f64 and finite
//! differences, replay against propagation, quaternion-scale invariance; and an integrator tolerance
//! study on the reference capsule (printed, loosely asserted).

mod common;

use nalgebra::{Const, U1};
use num_dual::DualSVec64;
use proptest::prelude::*;
use rangefit::physics::eom::derivative;
use rangefit::physics::frames::{dcm, euler_from_quat, quat_from_euler, wrap_pi};
use rangefit::physics::{
    AeroModel, Atmosphere, BodyProperties, Coefficient, FlightContext, Scalar, StateVector, Term,
    STATE_LEN,
};
use rangefit::simulate::spec::{aero_from_file, AeroTermsFile, InitialStateFile};
use rangefit::simulate::{propagate, replay, IntegratorSettings, StepRecord};
use serde::Deserialize;

/// Cases per property: enough to sample the flight envelope, few enough to run in seconds.
const CASES: u32 = 64;

/// Term shapes `(coefficient, alpha_power, mach_power)` of the random RHS models: every coefficient,
/// α and Mach dependence.
const SHAPES: [(Coefficient, u32, u32); N_TERMS] = [
    (Coefficient::CA, 0, 0),
    (Coefficient::CA, 2, 0),
    (Coefficient::CA, 0, 1),
    (Coefficient::CN, 1, 0),
    (Coefficient::CN, 1, 1),
    (Coefficient::Cm, 1, 0),
    (Coefficient::Cm, 3, 0),
    (Coefficient::Cmqs, 0, 0),
    (Coefficient::Cmqs, 2, 0),
    (Coefficient::Clp, 0, 0),
    (Coefficient::Cl0, 0, 0),
    (Coefficient::Cnp, 1, 0),
];
/// Typical magnitude of each term in [`SHAPES`]; random values are drawn in ±2× these.
const TERM_SCALE: [f64; N_TERMS] = [
    1.5, 1.0, 0.05, 2.0, 0.1, 0.2, 0.5, 5.0, 10.0, 0.02, 0.005, 0.5,
];
/// Number of aero terms of the random RHS models.
const N_TERMS: usize = 12;
/// Inputs of the RHS Jacobian: the state and the term values.
const N_IN: usize = STATE_LEN + N_TERMS;

/// A body with unequal transverse inertias and products of inertia, so every path of Euler's
/// equations is exercised.
fn asymmetric_body() -> BodyProperties {
    BodyProperties {
        mass_kg: 0.62,
        diameter_m: 0.05,
        ixx_kg_m2: 1.6e-4,
        iyy_kg_m2: 1.1e-4,
        izz_kg_m2: 1.2e-4,
        products_kg_m2: [2e-6, -3e-6, 1e-6],
        xcg_m: None,
    }
}

/// One random flight condition for the RHS properties.
#[derive(Debug, Clone)]
struct RhsCase {
    /// State vector (quaternion not normalised).
    y: StateVector<f64>,
    /// Model with the [`SHAPES`] terms.
    aero: AeroModel,
    /// Speed, m/s.
    speed: f64,
}

prop_compose! {
    /// Speed 150–1100 m/s, total incidence 0.02–0.6 rad at any cross-flow orientation, any attitude,
    /// quaternion scaled by 0.5–2, rates up to 500 rad/s roll and 50 rad/s pitch/yaw, random terms.
    fn rhs_case()(
        speed in 150.0f64..1100.0,
        alpha_t in 0.02f64..0.6,
        phi_c in 0.0f64..std::f64::consts::TAU,
        euler in (-3.1f64..3.1, -1.4f64..1.4, -3.1f64..3.1),
        scale in 0.5f64..2.0,
        pos in prop::array::uniform3(-10.0f64..10.0),
        p in -500.0f64..500.0,
        qr in prop::array::uniform2(-50.0f64..50.0),
        values in prop::array::uniform12(-2.0f64..2.0),
        mach_ref in 0.5f64..3.0,
    ) -> RhsCase {
        let q = quat_from_euler(euler.0, euler.1, euler.2);
        let m = dcm(&q);
        let vb = [
            speed * alpha_t.cos(),
            speed * alpha_t.sin() * phi_c.cos(),
            speed * alpha_t.sin() * phi_c.sin(),
        ];
        let vr = [0, 1, 2].map(|i| m[i][0] * vb[0] + m[i][1] * vb[1] + m[i][2] * vb[2]);
        let q = q.map(|v| v * scale);
        let y = [
            pos[0], pos[1], pos[2], vr[0], vr[1], vr[2], q[0], q[1], q[2], q[3], p, qr[0], qr[1],
        ];
        let terms = SHAPES
            .iter()
            .zip(values.iter().zip(&TERM_SCALE))
            .map(|(&(coefficient, alpha_power, mach_power), (v, s))| Term {
                coefficient,
                alpha_power,
                mach_power,
                alpha_form: Default::default(),
                value: v * s,
            })
            .collect();
        RhsCase { y, aero: AeroModel { mach_ref, terms, tables: vec![] , mach_limits: None }, speed }
    }
}

/// Context of the asymmetric body in sea-level air under standard gravity.
fn rhs_context() -> FlightContext {
    FlightContext::new(
        &asymmetric_body(),
        &Atmosphere::dry_air(101_325.0, 288.15),
        9.80665,
    )
}

/// Derivative part of a dual vector.
fn grad<const N: usize>(x: &DualSVec64<N>) -> [f64; N] {
    let v = x.eps.unwrap_generic(Const::<N>, U1);
    std::array::from_fn(|i| v[i])
}

/// A model whose term values are the given scalars.
fn with_values<T: Scalar>(aero: &AeroModel, values: &[T]) -> AeroModel<T> {
    AeroModel {
        mach_ref: aero.mach_ref,
        terms: aero
            .terms
            .iter()
            .zip(values)
            .map(|(t, &value)| Term {
                coefficient: t.coefficient,
                alpha_power: t.alpha_power,
                mach_power: t.mach_power,
                alpha_form: t.alpha_form,
                value,
            })
            .collect(),
        tables: vec![],
        mach_limits: None,
    }
}

// ---------------------------------------------------------------------------------------------
// RHS: dual against f64
// ---------------------------------------------------------------------------------------------

/// The value part of a dual evaluation is not bitwise the f64 one: num-dual divides by multiplying
/// with the reciprocal (`a·(1/b)`, one extra rounding) and takes atan2's value from f64. Outputs that
/// are sums of cancelling contributions (ṗ through products of inertia) then differ by ~10 ulps of
/// the output; relative to the output's scale F (its largest contribution, see [`row_scale`]) the
/// difference is a few ulps: 1e-14·F allows ~45 ulps.
const DUAL_VALUE_TOL: f64 = 1e-14;

/// Central-difference truncation error ~h²f‴/6 with h = 1e-6 of the input's scale is ~1e-9
/// relative at the smallest incidence (0.02 rad, where α_t varies on 0.02·V); measured below 1e-7
/// with rounding. 1e-6 relative leaves margin.
const FD_REL_TOL: f64 = 1e-6;
/// Rounding in a central difference: a few tens of roundings of size ε·F (F the output's scale, see
/// [`row_scale`]) divided by 2h; measured up to 6e-16·F/h. 1e-14·F/h leaves margin.
const FD_ROUND_TOL: f64 = 1e-14;
/// Relative finite-difference step.
const FD_STEP: f64 = 1e-6;

/// The finite-difference step scale of each RHS input: position 1 m, velocity V, quaternion 1,
/// rates 10 rad/s (or the rate itself if larger), terms their magnitude or 0.01.
fn input_scale(case: &RhsCase, k: usize) -> f64 {
    match k {
        0..=2 => 1.0,
        3..=5 => case.speed,
        6..=9 => 1.0,
        10..=12 => case.y[k].abs().max(10.0),
        _ => case.aero.terms[k - STATE_LEN].value.abs().max(0.01),
    }
}

/// The RHS as a function of the flat input vector `[state, term values]`, in f64.
fn rhs_flat(ctx: &FlightContext, case: &RhsCase, x: &[f64; N_IN]) -> StateVector<f64> {
    let y: StateVector<f64> = std::array::from_fn(|i| x[i]);
    derivative(&y, ctx, &with_values(&case.aero, &x[STATE_LEN..]))
}

/// The RHS in dual numbers seeded on every state component and term value: values and Jacobian.
fn rhs_dual(ctx: &FlightContext, case: &RhsCase) -> ([f64; STATE_LEN], Vec<[f64; N_IN]>) {
    let yd: StateVector<DualSVec64<N_IN>> =
        std::array::from_fn(|i| DualSVec64::from_re(case.y[i]).derivative(i));
    let vals: Vec<DualSVec64<N_IN>> = case
        .aero
        .terms
        .iter()
        .enumerate()
        .map(|(j, t)| DualSVec64::from_re(t.value).derivative(STATE_LEN + j))
        .collect();
    let fd = derivative(&yd, ctx, &with_values(&case.aero, &vals));
    (fd.map(|v| v.re), fd.iter().map(grad).collect())
}

/// Scale F of an output: its value plus its largest change per unit relative change of an input,
/// `|f| + max_k |∂f/∂x_k| s_k` — the size of the contributions it is summed from.
fn row_scale(value: f64, row: &[f64], scales: &[f64]) -> f64 {
    value.abs()
        + row
            .iter()
            .zip(scales)
            .map(|(j, s)| (j * s).abs())
            .fold(0.0, f64::max)
}

proptest! {
    #![proptest_config(common::proptest_config(CASES))]

    /// The value of the RHS in dual numbers equals the f64 RHS to a few ulps of its scale.
    #[test]
    fn rhs_dual_value_matches_f64(case in rhs_case()) {
        let ctx = rhs_context();
        let f = derivative(&case.y, &ctx, &case.aero);
        let (fd, jac) = rhs_dual(&ctx, &case);
        let scales: [f64; N_IN] = std::array::from_fn(|k| input_scale(&case, k));
        for i in 0..STATE_LEN {
            let big = row_scale(f[i], &jac[i], &scales);
            prop_assert!(
                (fd[i] - f[i]).abs() <= DUAL_VALUE_TOL * big,
                "component {i}: {} vs {} (scale {big:e})", fd[i], f[i]
            );
        }
    }

    /// The dual derivative of the RHS w.r.t. every state component and term value agrees with
    /// central finite differences.
    #[test]
    fn rhs_dual_jacobian_matches_finite_differences(case in rhs_case()) {
        let ctx = rhs_context();
        let (f, jac) = rhs_dual(&ctx, &case);
        let mut x = [0.0; N_IN];
        x[..STATE_LEN].copy_from_slice(&case.y);
        for (j, t) in case.aero.terms.iter().enumerate() {
            x[STATE_LEN + j] = t.value;
        }
        let scales: [f64; N_IN] = std::array::from_fn(|k| input_scale(&case, k));
        for k in 0..N_IN {
            let h = FD_STEP * scales[k];
            let (mut xp, mut xm) = (x, x);
            xp[k] += h;
            xm[k] -= h;
            let (fp, fm) = (rhs_flat(&ctx, &case, &xp), rhs_flat(&ctx, &case, &xm));
            for i in 0..STATE_LEN {
                let num = (fp[i] - fm[i]) / (xp[k] - xm[k]);
                let big = row_scale(f[i], &jac[i], &scales);
                let tol = FD_REL_TOL * jac[i][k].abs() + FD_ROUND_TOL * big / h;
                prop_assert!(
                    (jac[i][k] - num).abs() <= tol,
                    "∂f{i}/∂x{k}: dual {} vs FD {num} (tol {tol:e})",
                    jac[i][k]
                );
            }
        }
    }

    /// The RHS normalises the quaternion: q and k·q give the same accelerations (bitwise for k = 2,
    /// where the scaling is exact), and q̇ scales with k.
    #[test]
    fn rhs_invariant_to_quaternion_scale(case in rhs_case(), k in 0.1f64..10.0) {
        let ctx = rhs_context();
        let f = derivative(&case.y, &ctx, &case.aero);
        let scaled = |s: f64| {
            let mut y = case.y;
            for v in &mut y[6..10] {
                *v *= s;
            }
            derivative(&y, &ctx, &case.aero)
        };
        let f2 = scaled(2.0);
        prop_assert_eq!(&f[..6], &f2[..6]);
        prop_assert_eq!(&f[10..], &f2[10..]);
        for i in 6..10 {
            prop_assert_eq!(f2[i], 2.0 * f[i]);
        }
        let fk = scaled(k);
        let acc = (f[3] * f[3] + f[4] * f[4] + f[5] * f[5]).sqrt();
        let wdot = (f[10] * f[10] + f[11] * f[11] + f[12] * f[12]).sqrt();
        for i in 3..6 {
            prop_assert!((fk[i] - f[i]).abs() <= QUAT_SCALE_REL_TOL * acc, "{i}: {} vs {}", fk[i], f[i]);
        }
        for i in 10..13 {
            prop_assert!((fk[i] - f[i]).abs() <= QUAT_SCALE_REL_TOL * wdot, "{i}: {} vs {}", fk[i], f[i]);
        }
    }
}

/// For a general scale k the normalised quaternion differs from the unscaled one by an ulp or two,
/// which the DCM and the body velocity carry into the accelerations: 1e-13 of their magnitude.
const QUAT_SCALE_REL_TOL: f64 = 1e-13;

// ---------------------------------------------------------------------------------------------
// Trajectories: the reference capsule and perturbations of it
// ---------------------------------------------------------------------------------------------

#[derive(Deserialize)]
struct ModelFile {
    mass_kg: f64,
    diameter_m: f64,
    ixx_kg_m2: f64,
    iyy_kg_m2: f64,
    izz_kg_m2: Option<f64>,
}
#[derive(Deserialize)]
struct AtmosphereFile {
    pressure_pa: f64,
    temperature_k: f64,
}
#[derive(Deserialize)]
struct CaseFile {
    model: ModelFile,
    atmosphere: AtmosphereFile,
    aero: AeroTermsFile,
    mach_ref: f64,
    initial: InitialStateFile,
}
#[derive(Deserialize)]
struct RowFile {
    t_s: f64,
}
#[derive(Deserialize)]
struct TruthFile {
    case: CaseFile,
    rows: Vec<RowFile>,
}

/// The reference capsule REF-CAP-01: context, model, initial state and its 48 station times.
struct Capsule {
    ctx: FlightContext,
    aero: AeroModel,
    y0: StateVector<f64>,
    times: Vec<f64>,
}

/// Load REF-CAP-01 from `tests/data/reference`.
fn capsule() -> Capsule {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/reference/REF-CAP-01.truth.json"
    );
    let truth: TruthFile = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let c = truth.case;
    let body = BodyProperties {
        mass_kg: c.model.mass_kg,
        diameter_m: c.model.diameter_m,
        ixx_kg_m2: c.model.ixx_kg_m2,
        iyy_kg_m2: c.model.iyy_kg_m2,
        izz_kg_m2: c.model.izz_kg_m2.unwrap_or(c.model.iyy_kg_m2),
        products_kg_m2: [0.0; 3],
        xcg_m: None,
    };
    let atm = Atmosphere::dry_air(c.atmosphere.pressure_pa, c.atmosphere.temperature_k);
    Capsule {
        ctx: FlightContext::new(&body, &atm, 9.80665),
        aero: aero_from_file(&c.aero, c.mach_ref).unwrap(),
        y0: c.initial.state_vector(),
        times: truth.rows.iter().map(|r| r.t_s).collect(),
    }
}

/// Inputs seeded in the trajectory derivative: five initial-state components and three terms.
const SEED_STATE: [usize; 5] = [3, 5, 8, 11, 12];
/// The seeded aero terms `(coefficient, alpha_power, mach_power)`, all present in REF-CAP-01.
const SEED_TERMS: [(Coefficient, u32, u32); 3] = [
    (Coefficient::CA, 0, 0),
    (Coefficient::Cm, 1, 0),
    (Coefficient::Cmqs, 0, 0),
];
/// Number of seeded inputs.
const N_SEED: usize = SEED_STATE.len() + SEED_TERMS.len();

/// A perturbed capsule flight over its first 12 stations (~38 m).
#[derive(Debug, Clone)]
struct FlightCase {
    y0: StateVector<f64>,
    aero: AeroModel,
}

prop_compose! {
    /// The capsule with random initial attitude (pitch 0–8°, yaw ±5°), rates (±10 rad/s), speed
    /// (800–1000 m/s) and stable-to-mildly-undamped C_mα, C_mqs, C_A0.
    fn flight_case()(
        pitch_deg in 0.0f64..8.0,
        yaw_deg in -5.0f64..5.0,
        roll_deg in -180.0f64..180.0,
        vx in 800.0f64..1000.0,
        rates in prop::array::uniform3(-10.0f64..10.0),
        ca0 in 1.3f64..1.7,
        cma in -0.2f64..-0.06,
        cmqs in -3.0f64..0.3,
    ) -> FlightCase {
        let cap = capsule();
        let mut y0 = cap.y0;
        let q = quat_from_euler(roll_deg.to_radians(), pitch_deg.to_radians(), yaw_deg.to_radians());
        y0[6..10].copy_from_slice(&q);
        y0[3] = vx;
        y0[10..13].copy_from_slice(&rates);
        let mut aero = cap.aero;
        for t in &mut aero.terms {
            match (t.coefficient, t.alpha_power, t.mach_power) {
                (Coefficient::CA, 0, 0) => t.value = ca0,
                (Coefficient::Cm, 1, 0) => t.value = cma,
                (Coefficient::Cmqs, 0, 0) => t.value = cmqs,
                _ => {}
            }
        }
        FlightCase { y0, aero }
    }
}

/// Index in `aero.terms` of each seeded term.
fn seed_term_indices(aero: &AeroModel) -> [usize; 3] {
    SEED_TERMS.map(|(c, a, m)| {
        aero.terms
            .iter()
            .position(|t| t.coefficient == c && t.alpha_power == a && t.mach_power == m)
            .expect("seeded term present")
    })
}

/// The seeded input values `[state components…, term values…]` of a flight.
fn seed_values(case: &FlightCase) -> [f64; N_SEED] {
    let idx = seed_term_indices(&case.aero);
    std::array::from_fn(|k| {
        if k < SEED_STATE.len() {
            case.y0[SEED_STATE[k]]
        } else {
            case.aero.terms[idx[k - SEED_STATE.len()]].value
        }
    })
}

/// The flight's initial state and model with the seeded inputs replaced by `x`.
fn with_seeds<T: Scalar>(case: &FlightCase, x: &[T; N_SEED]) -> (StateVector<T>, AeroModel<T>) {
    let mut y0: StateVector<T> = case.y0.map(|v| T::from(v));
    for (k, &i) in SEED_STATE.iter().enumerate() {
        y0[i] = x[k];
    }
    let mut aero = case.aero.lift::<T>();
    for (k, &j) in seed_term_indices(&case.aero).iter().enumerate() {
        aero.terms[j].value = x[SEED_STATE.len() + k];
    }
    (y0, aero)
}

/// Replay in f64 with the seeded inputs set to `x`.
fn replay_at(
    ctx: &FlightContext,
    case: &FlightCase,
    x: &[f64; N_SEED],
    rec: &StepRecord,
) -> Vec<StateVector<f64>> {
    let (y0, aero) = with_seeds(case, x);
    replay(ctx, &aero, y0, rec)
}

/// Fresh adaptive propagation with the seeded inputs set to `x`.
fn propagate_at(
    ctx: &FlightContext,
    case: &FlightCase,
    x: &[f64; N_SEED],
    times: &[f64],
) -> Vec<StateVector<f64>> {
    let (y0, aero) = with_seeds(case, x);
    propagate(ctx, &aero, 0.0, y0, times, IntegratorSettings::default())
        .unwrap()
        .states
}

/// Scale of each seeded input for the difference step: state components their magnitude or 1
/// (m/s, quaternion, rad/s), whichever is larger; term values their magnitude or 0.1.
fn seed_scale(x: &[f64; N_SEED]) -> [f64; N_SEED] {
    std::array::from_fn(|k| {
        if k < SEED_STATE.len() {
            x[k].abs().max(1.0)
        } else {
            x[k].abs().max(0.1)
        }
    })
}

/// Replay of the same steps is a fixed smooth map of the inputs: central differences at 1e-6 of the
/// input's scale have negligible truncation error; 1e-7 relative allows for curvature (measured
/// contributions below 1e-8).
const REPLAY_FD_REL_TOL: f64 = 1e-7;
/// Rounding in replay differences, relative to the output's scale F over h as for
/// [`FD_ROUND_TOL`]: the states carry rounding of a few ε·F; measured up to 3.3e-15·F/h.
const REPLAY_FD_ROUND_TOL: f64 = 1e-13;
/// Fresh propagations take slightly different adaptive steps for the perturbed inputs, so their
/// difference also carries the change of the discretisation error (global error ~1e-9 relative,
/// over a relative step of 1e-4: ~1e-5 of the output's sensitivity; measured up to 6e-6). Loose:
/// 1e-3 of the output's row scale, since step-selection jumps are possible.
const PROPAGATE_FD_TOL: f64 = 1e-3;
/// Absolute floor of the propagation comparison, relative to the output's magnitude: outputs with
/// no sensitivity (the roll rate of an axisymmetric body without roll moments) have dual
/// derivatives of rounding size (~1e-16) while their differences are exactly zero.
const PROPAGATE_FD_FLOOR: f64 = 1e-9;
/// Relative step of the fresh-propagation differences (larger, to dominate step-selection noise).
const PROPAGATE_FD_STEP: f64 = 1e-4;

proptest! {
    #![proptest_config(common::proptest_config(CASES))]

    /// `replay` in f64 on `propagate`'s record reproduces its states exactly: same steps, same
    /// arithmetic.
    #[test]
    fn replay_reproduces_propagate(case in flight_case()) {
        let cap = capsule();
        let prop = propagate(&cap.ctx, &case.aero, 0.0, case.y0, &cap.times, IntegratorSettings::default()).unwrap();
        let rep = replay(&cap.ctx, &case.aero, case.y0, &prop.record);
        prop_assert_eq!(rep.len(), prop.states.len());
        for (a, b) in rep.iter().zip(&prop.states) {
            prop_assert_eq!(a, b);
        }
    }

    /// The dual-number derivative of a replayed trajectory w.r.t. initial-state components and aero
    /// terms agrees with central differences of f64 replays on the same steps, and roughly with
    /// differences of fresh propagations.
    ///
    /// A random run (CI, 2026-12-17, before the seed was fixed) found a flight where
    /// `trajectory_derivative_matches_finite_differences` fails: output 11, y7, input 6, dual
    /// −5.028184e-4 against the replay's difference −5.028206e-4 (4e-6 relative, tolerance 3e-9;
    /// proptest seed `cc 67694418d473999af661181bac541734633239a9c50aef609ea48d33328b3e71`). It fails
    /// the same way on the code of before that session: open, not yet explained.
    #[test]
    fn trajectory_derivative_matches_finite_differences(case in flight_case()) {
        let cap = capsule();
        let times = &cap.times[..12];
        let ctx = &cap.ctx;
        let prop = propagate(ctx, &case.aero, 0.0, case.y0, times, IntegratorSettings::default()).unwrap();
        let x = seed_values(&case);
        let xd: [DualSVec64<N_SEED>; N_SEED] =
            std::array::from_fn(|k| DualSVec64::from_re(x[k]).derivative(k));
        let (y0d, aerod) = with_seeds(&case, &xd);
        let traj = replay(ctx, &aerod, y0d, &prop.record);
        let scales = seed_scale(&x);
        // Sensitivities [output][component][input] and the state at each output.
        let jac: Vec<Vec<[f64; N_SEED]>> =
            traj.iter().map(|y| y.iter().map(grad).collect()).collect();
        for k in 0..N_SEED {
            // Central differences of `run` in input k with relative step `step`, per output.
            let diff = |step: f64, run: &dyn Fn(&[f64; N_SEED]) -> Vec<StateVector<f64>>| {
                let (mut xp, mut xm) = (x, x);
                xp[k] += step * scales[k];
                xm[k] -= step * scales[k];
                let (yp, ym) = (run(&xp), run(&xm));
                let dx = xp[k] - xm[k];
                yp.iter()
                    .zip(&ym)
                    .map(|(a, b)| std::array::from_fn::<f64, STATE_LEN, _>(|i| (a[i] - b[i]) / dx))
                    .collect::<Vec<_>>()
            };
            let fd_replay = diff(FD_STEP, &|xx| replay_at(ctx, &case, xx, &prop.record));
            let fd_prop = diff(PROPAGATE_FD_STEP, &|xx| propagate_at(ctx, &case, xx, times));
            for (o, y) in traj.iter().enumerate() {
                for i in 0..STATE_LEN {
                    let ad = jac[o][i][k];
                    let big = row_scale(y[i].re, &jac[o][i], &scales);
                    let row = big - y[i].re.abs();
                    let h = FD_STEP * scales[k];
                    let tol = REPLAY_FD_REL_TOL * ad.abs() + REPLAY_FD_ROUND_TOL * big / h;
                    prop_assert!(
                        (ad - fd_replay[o][i]).abs() <= tol,
                        "output {o}, y{i}, input {k}: dual {ad} vs replay FD {} (tol {tol:e})",
                        fd_replay[o][i]
                    );
                    // Compared as changes per unit relative input change.
                    let ep = (ad - fd_prop[o][i]).abs() * scales[k];
                    prop_assert!(
                        ep <= PROPAGATE_FD_TOL * row + PROPAGATE_FD_FLOOR * big,
                        "output {o}, y{i}, input {k}: dual {ad} vs propagate FD {}",
                        fd_prop[o][i]
                    );
                }
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Integrator tolerance study
// ---------------------------------------------------------------------------------------------

/// Foundation-issue accuracy at the default tolerance 1e-10: position 1e-5 m (noise 5e-4 m).
const STUDY_POSITION_TOL_M: f64 = 1e-5;
/// Same, angles: 1e-4 deg (noise 0.15 deg).
const STUDY_ANGLE_TOL_DEG: f64 = 1e-4;

/// Max position (m) and Euler angle (deg) difference between two runs at the same outputs.
fn max_differences(a: &[StateVector<f64>], b: &[StateVector<f64>]) -> (f64, f64) {
    let (mut dp, mut da) = (0.0f64, 0.0f64);
    for (ya, yb) in a.iter().zip(b) {
        for i in 0..3 {
            dp = dp.max((ya[i] - yb[i]).abs());
        }
        let ea = euler_from_quat(&[ya[6], ya[7], ya[8], ya[9]]);
        let eb = euler_from_quat(&[yb[6], yb[7], yb[8], yb[9]]);
        for (x, y) in [(ea.0, eb.0), (ea.1, eb.1), (ea.2, eb.2)] {
            da = da.max(wrap_pi(x - y).abs().to_degrees());
        }
    }
    (dp, da)
}

/// Reference capsule over its 48 stations at tolerances 1e-7..1e-11 against a 1e-12 run: prints
/// max position and angle error and step counts, to choose the fit tolerance.
#[test]
fn integrator_tolerance_study() {
    let cap = capsule();
    let run = |tolerance: f64| {
        let settings = IntegratorSettings {
            tolerance,
            ..Default::default()
        };
        propagate(&cap.ctx, &cap.aero, 0.0, cap.y0, &cap.times, settings).unwrap()
    };
    let reference = run(1e-12);
    println!(
        "REF-CAP-01, 48 stations, against tolerance 1e-12 ({} steps):",
        reference.record.len()
    );
    for exp in 7..=11 {
        let tol = 10f64.powi(-exp);
        let p = run(tol);
        let (dp, da) = max_differences(&p.states, &reference.states);
        println!(
            "  tolerance 1e-{exp}: {:5} steps, max |Δpos| = {dp:.2e} m, max |Δangle| = {da:.2e} deg",
            p.record.len()
        );
        if exp == 10 {
            assert!(dp < STUDY_POSITION_TOL_M, "{dp:e} m");
            assert!(da < STUDY_ANGLE_TOL_DEG, "{da:e} deg");
        }
    }
}
