//! Closed-form cases: motions of the 6-DoF model that have an exact analytic solution.
//!
//! Each tolerance is a named constant with the reason for its size. Unless stated otherwise the
//! integrator runs at its default settings (local tolerance 1e-10), so the tolerances are set by the
//! accumulated global error of Dormand–Prince 5(4), not by any approximation in the closed form.

use rangefit::physics::eom::derivative;
use rangefit::physics::frames::{dcm, euler_from_quat, quat_from_euler};
use rangefit::physics::{
    AeroModel, Atmosphere, BodyProperties, Coefficient, FlightContext, StateVector, Term,
};
use rangefit::simulate::{crossings, propagate, IntegratorSettings};

/// Standard gravity, m/s².
const G: f64 = 9.80665;

/// A capsule-sized body (REF-CAP-01's mass properties): m = 0.62 kg, D = 50 mm.
fn capsule_body() -> BodyProperties {
    BodyProperties {
        mass_kg: 0.62,
        diameter_m: 0.05,
        ixx_kg_m2: 1.6e-4,
        iyy_kg_m2: 1.1e-4,
        izz_kg_m2: 1.1e-4,
        products_kg_m2: [0.0; 3],
        xcg_m: None,
    }
}

/// Sea-level-like dry air, 101325 Pa and 293.15 K.
fn air() -> Atmosphere {
    Atmosphere::dry_air(101_325.0, 293.15)
}

/// A model with one constant-exponent term per `(coefficient, alpha_power, value)` entry.
fn model(terms: &[(Coefficient, u32, f64)]) -> AeroModel {
    AeroModel {
        mach_ref: 0.0,
        terms: terms
            .iter()
            .map(|&(coefficient, alpha_power, value)| Term {
                coefficient,
                alpha_power,
                mach_power: 0,
                alpha_form: Default::default(),
                value,
            })
            .collect(),
        tables: vec![],
        mach_limits: None,
    }
}

/// A state from position, range-frame velocity, Euler angles (roll, pitch, yaw; rad) and body rates.
fn state(pos: [f64; 3], vel: [f64; 3], euler: [f64; 3], rates: [f64; 3]) -> StateVector<f64> {
    let q = quat_from_euler(euler[0], euler[1], euler[2]);
    [
        pos[0], pos[1], pos[2], vel[0], vel[1], vel[2], q[0], q[1], q[2], q[3], rates[0], rates[1],
        rates[2],
    ]
}

/// `n` equally spaced output times in `(0, t_end]`.
fn times(t_end: f64, n: usize) -> Vec<f64> {
    (1..=n).map(|i| t_end * i as f64 / n as f64).collect()
}

/// Body-to-range DCM of a state's (normalised) quaternion.
fn attitude(y: &StateVector<f64>) -> [[f64; 3]; 3] {
    let q = [y[6], y[7], y[8], y[9]];
    let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
    dcm(&[q[0] / n, q[1] / n, q[2] / n, q[3] / n])
}

fn mat_vec(m: &[[f64; 3]; 3], v: [f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|i| m[i][0] * v[0] + m[i][1] * v[1] + m[i][2] * v[2])
}

fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// Rotate `v` by angle `angle` about the unit axis `k` (Rodrigues' formula).
fn rotate(v: [f64; 3], k: [f64; 3], angle: f64) -> [f64; 3] {
    let (s, c) = angle.sin_cos();
    let kxv = cross(k, v);
    let kdv = dot(k, v);
    [0, 1, 2].map(|i| v[i] * c + kxv[i] * s + k[i] * kdv * (1.0 - c))
}

// ---------------------------------------------------------------------------------------------
// Vacuum parabola
// ---------------------------------------------------------------------------------------------

/// The exact solution is quadratic in t and DP5 integrates polynomials of degree ≤ 5 exactly, so
/// only rounding remains: ~100 steps × a few ulps of |r| ≈ 1e-13 relative; 1e-12 leaves margin.
const VACUUM_REL_TOL: f64 = 1e-12;

/// No aerodynamic terms: the forces are exactly zero, only gravity acts.
/// `X = X₀ + Ẋ₀ t`, `Y = Y₀ + Ẏ₀ t`, `Z = Z₀ + Ż₀ t + g t²/2` (Z down).
#[test]
fn vacuum_parabola() {
    let ctx = FlightContext::new(&capsule_body(), &air(), G);
    let aero = model(&[]);
    let y0 = state(
        [1.0, 0.01, -0.02],
        [900.0, 2.0, -30.0],
        [0.1, 0.05, -0.02],
        [0.0; 3],
    );
    let ts = times(1.0, 20);
    let prop = propagate(&ctx, &aero, 0.0, y0, &ts, IntegratorSettings::default()).unwrap();
    let mut worst = 0.0f64;
    for (&t, y) in ts.iter().zip(&prop.states) {
        let expect = [
            y0[0] + y0[3] * t,
            y0[1] + y0[4] * t,
            y0[2] + y0[5] * t + 0.5 * G * t * t,
        ];
        let scale = norm(expect);
        for i in 0..3 {
            worst = worst.max((y[i] - expect[i]).abs() / scale);
        }
        // No rates, no moments: the attitude is untouched.
        assert_eq!(&y[6..13], &y0[6..13]);
    }
    println!("vacuum parabola: max relative position error {worst:.2e}");
    assert!(worst < VACUUM_REL_TOL, "{worst:e}");
}

// ---------------------------------------------------------------------------------------------
// Torque-free symmetric rigid body
// ---------------------------------------------------------------------------------------------

/// H and T are exact invariants; DP5 conserves them only to its global error: ~270 steps at local
/// tolerance 1e-10 bound the drift near 3e-8 relative (measured 2e-11 for H, 9e-12 for T).
const INVARIANT_REL_TOL: f64 = 1e-8;
/// Phase of the transverse rate after 9 rad of body coning: the global error of the same
/// integration, as a rotation angle (bound ~3e-8 rad, measured 2e-10 rad); 1e-7 rad leaves margin.
const CONING_TOL_RAD: f64 = 1e-7;
/// Nose direction after 29 rad of precession: the same bound (measured 3e-11 rad).
const NOSE_TOL_RAD: f64 = 1e-7;

/// Torque-free axisymmetric body (`I_yy = I_zz = I_t ≠ I_xx`, no aero, g = 0).
///
/// Euler's equations `I ω̇ = −ω × Iω` give `ṗ = 0`, `q̇ = ν' r`, `ṙ = −ν' q` with
/// `ν' = (I_t − I_xx)/I_t · p`, so the body-axis transverse rate `q + i r` turns as
/// `(q₀ + i r₀) exp(i ν t)` with `ν = p (I_xx − I_t)/I_t` (Goldstein, *Classical Mechanics*,
/// 3rd ed., §5.7, eq. 5.70 ff., there written for body axes).
/// Writing `ω = H/I_t + p (1 − I_xx/I_t) e_x` gives `ė_x = ω × e_x = (H/I_t) × e_x`: the nose turns
/// about the fixed angular momentum `H = C_RB I ω` at exactly `|H|/I_t` (the inertial precession).
/// Angular momentum and rotational energy `½ ωᵀIω` are conserved.
#[test]
fn torque_free_symmetric_body() {
    let body = capsule_body();
    let ctx = FlightContext::new(&body, &air(), 0.0);
    let aero = model(&[]);
    let (ixx, it) = (body.ixx_kg_m2, body.iyy_kg_m2);
    let (p0, q0, r0) = (200.0, 30.0, -20.0);
    let y0 = state([0.0; 3], [900.0, 0.0, 0.0], [0.3, 0.2, -0.1], [p0, q0, r0]);
    let ts = times(0.1, 50);
    let prop = propagate(&ctx, &aero, 0.0, y0, &ts, IntegratorSettings::default()).unwrap();

    let momentum =
        |y: &StateVector<f64>| mat_vec(&attitude(y), [ixx * y[10], it * y[11], it * y[12]]);
    let energy =
        |y: &StateVector<f64>| 0.5 * (ixx * y[10] * y[10] + it * (y[11] * y[11] + y[12] * y[12]));
    let h0 = momentum(&y0);
    let t0 = energy(&y0);
    let h_hat = h0.map(|v| v / norm(h0));
    let precession = norm(h0) / it;
    let nu = p0 * (ixx - it) / it;
    let nose0 = mat_vec(&attitude(&y0), [1.0, 0.0, 0.0]);

    let (mut dh, mut de, mut dphase, mut dnose) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for (&t, y) in ts.iter().zip(&prop.states) {
        let h = momentum(y);
        dh = dh.max(norm([h[0] - h0[0], h[1] - h0[1], h[2] - h0[2]]) / norm(h0));
        de = de.max((energy(y) - t0).abs() / t0);
        // Transverse rate: expected (q₀ + i r₀) e^{iνt}.
        let (s, c) = (nu * t).sin_cos();
        let (qe, re) = (q0 * c - r0 * s, q0 * s + r0 * c);
        let wt = (q0 * q0 + r0 * r0).sqrt();
        dphase = dphase.max(((y[11] - qe).powi(2) + (y[12] - re).powi(2)).sqrt() / wt);
        // Nose: e_x(0) turned about Ĥ by |H| t / I_t.
        let expect = rotate(nose0, h_hat, precession * t);
        let nose = mat_vec(&attitude(y), [1.0, 0.0, 0.0]);
        dnose = dnose.max(norm([0, 1, 2].map(|i| nose[i] - expect[i])));
        assert!((y[10] - p0).abs() <= INVARIANT_REL_TOL * p0.abs());
    }
    println!(
        "torque-free: ν = {nu:.3} rad/s, |H|/I_t = {precession:.3} rad/s, {} steps; \
         |ΔH|/|H| = {dh:.2e}, ΔT/T = {de:.2e}, coning phase {dphase:.2e} rad, nose {dnose:.2e} rad",
        prop.record.len()
    );
    assert!(dh < INVARIANT_REL_TOL, "angular momentum drift {dh:e}");
    assert!(de < INVARIANT_REL_TOL, "energy drift {de:e}");
    assert!(dphase < CONING_TOL_RAD, "coning phase error {dphase:e}");
    assert!(dnose < NOSE_TOL_RAD, "nose direction error {dnose:e}");
}

// ---------------------------------------------------------------------------------------------
// Planar pitching
// ---------------------------------------------------------------------------------------------

/// Zero crossings and extrema are located by cubic Hermite interpolation between outputs spaced
/// T/400; its error, below (ωΔt)⁴/384 ≈ 1e-10 of a period, plus the integration error (~1e-10
/// relative) bound the measured frequency near 1e-9 (measured 7e-15); 1e-7 leaves margin.
const FREQUENCY_REL_TOL: f64 = 1e-7;
/// The decay rate from the logarithmic decrement of extrema whose heights are interpolated to
/// ~1e-10 relative, over 6 cycles (ln decrement ≈ 1): ~1e-9 of σ (measured 1e-11); 1e-6 leaves
/// margin.
const DECAY_REL_TOL: f64 = 1e-6;
/// Pointwise θ(t) against the closed form, relative to the amplitude: the integration error
/// over 38 rad of phase (bound ~1e-8, measured 1e-11); 1e-7 leaves margin.
const PITCH_REL_TOL: f64 = 1e-7;

/// Setup of the pitching cases: V along X, no drag, no normal force, no gravity.
struct Pitching {
    ctx: FlightContext,
    speed_m_s: f64,
    cm_alpha: f64,
    cmqs: f64,
}

impl Pitching {
    /// `q∞ S D / I_yy`, 1/s² per unit coefficient.
    fn k(&self) -> f64 {
        let c = &self.ctx;
        0.5 * c.density_kg_m3 * self.speed_m_s.powi(2) * c.area_m2 * c.diameter_m / c.inertia[1][1]
    }
    /// Undamped frequency `ω₀ = √(−q∞ S D C_mα / I_yy)`, rad/s.
    fn omega0(&self) -> f64 {
        (-self.k() * self.cm_alpha).sqrt()
    }
    /// Decay rate `σ = q∞ S D² C_mqs / (4 V I_yy)`, 1/s (negative when damped).
    fn sigma(&self) -> f64 {
        self.k() * self.cmqs * self.ctx.diameter_m / (4.0 * self.speed_m_s)
    }
    /// Damped frequency `ω_d = √(ω₀² − σ²)`.
    fn omega_d(&self) -> f64 {
        (self.omega0().powi(2) - self.sigma().powi(2)).sqrt()
    }
}

/// Roots of a sampled signal with slopes, each refined by bisection on the cubic Hermite interpolant.
fn hermite_roots(t: &[f64], f: &[f64], df: &[f64]) -> Vec<f64> {
    let mut roots = Vec::new();
    for i in 1..t.len() {
        if (f[i - 1] < 0.0) == (f[i] < 0.0) {
            continue;
        }
        let h = t[i] - t[i - 1];
        let herm = |s: f64| {
            let (s2, s3) = (s * s, s * s * s);
            (2.0 * s3 - 3.0 * s2 + 1.0) * f[i - 1]
                + (s3 - 2.0 * s2 + s) * h * df[i - 1]
                + (-2.0 * s3 + 3.0 * s2) * f[i]
                + (s3 - s2) * h * df[i]
        };
        let (mut lo, mut hi) = (0.0, 1.0);
        let lo_neg = herm(0.0) < 0.0;
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if (herm(mid) < 0.0) == lo_neg {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        roots.push(t[i - 1] + 0.5 * (lo + hi) * h);
    }
    roots
}

/// Cubic Hermite value of a sampled signal at `tq`.
fn hermite_at(t: &[f64], f: &[f64], df: &[f64], tq: f64) -> f64 {
    let i = t.partition_point(|&x| x < tq).clamp(1, t.len() - 1);
    let h = t[i] - t[i - 1];
    let s = (tq - t[i - 1]) / h;
    let (s2, s3) = (s * s, s * s * s);
    (2.0 * s3 - 3.0 * s2 + 1.0) * f[i - 1]
        + (s3 - 2.0 * s2 + s) * h * df[i - 1]
        + (-2.0 * s3 + 3.0 * s2) * f[i]
        + (s3 - s2) * h * df[i]
}

/// Simulate the planar pitching case and return `(times, θ, q, q̇)` sampled at T/400.
fn pitching_run(case: &Pitching, theta0: f64, cycles: f64) -> [Vec<f64>; 4] {
    let mut terms = vec![(Coefficient::Cm, 1, case.cm_alpha)];
    if case.cmqs != 0.0 {
        terms.push((Coefficient::Cmqs, 0, case.cmqs));
    }
    let aero = model(&terms);
    let y0 = state(
        [0.0; 3],
        [case.speed_m_s, 0.0, 0.0],
        [0.0, theta0, 0.0],
        [0.0; 3],
    );
    let period = 2.0 * std::f64::consts::PI / case.omega_d();
    let n = (400.0 * cycles) as usize;
    let ts = times(cycles * period, n);
    let prop = propagate(
        &case.ctx,
        &aero,
        0.0,
        y0,
        &ts,
        IntegratorSettings::default(),
    )
    .unwrap();
    let mut th = Vec::with_capacity(n + 1);
    let mut q = Vec::with_capacity(n + 1);
    let mut qd = Vec::with_capacity(n + 1);
    let mut all_t = vec![0.0];
    all_t.extend_from_slice(&ts);
    for y in std::iter::once(&y0).chain(&prop.states) {
        let (roll, pitch, yaw) = euler_from_quat(&[y[6], y[7], y[8], y[9]]);
        // The motion stays in the pitch plane: no roll, yaw, lateral rates or forces.
        assert!(roll.abs() < 1e-15 && yaw.abs() < 1e-15 && y[10] == 0.0 && y[12] == 0.0);
        assert_eq!(&y[3..6], &[case.speed_m_s, 0.0, 0.0]);
        th.push(pitch);
        q.push(y[11]);
        qd.push(derivative(y, &case.ctx, &aero)[11]);
    }
    [all_t, th, q, qd]
}

/// With `C_A = C_N = 0` and g = 0 the velocity is constant (along X) and, in the pitch plane,
/// `α_t = |θ|`, `e_c = (0, 0, sign θ)`, so `M_y = q∞ S D C_mα θ` exactly: `θ̈ = −ω₀² θ`,
/// `ω₀² = −q∞ S D C_mα / I_yy`. In this model the pitching is harmonic at any amplitude (the
/// moment is written along the unit cross-flow direction), so unlike linear theory with `sin α`
/// there is no O(α²) amplitude error; the tolerances are numerical only.
#[test]
fn planar_pitching_frequency() {
    let case = Pitching {
        ctx: FlightContext::new(&capsule_body(), &air(), 0.0),
        speed_m_s: 900.0,
        cm_alpha: -0.12,
        cmqs: 0.0,
    };
    let theta0 = 0.5f64.to_radians();
    let [t, th, q, _] = pitching_run(&case, theta0, 6.0);
    let roots = hermite_roots(&t, &th, &q);
    assert!(roots.len() >= 11, "{} zero crossings", roots.len());
    // Successive crossings are half a period apart: fit over the whole span.
    let half_periods = (roots.len() - 1) as f64;
    let omega = std::f64::consts::PI * half_periods / (roots[roots.len() - 1] - roots[0]);
    let w0 = case.omega0();
    let rel = (omega - w0) / w0;
    let worst = t
        .iter()
        .zip(&th)
        .map(|(&t, &th)| (th - theta0 * (w0 * t).cos()).abs() / theta0)
        .fold(0.0, f64::max);
    println!(
        "pitching: ω₀ = {w0:.6} rad/s, measured {omega:.6} rad/s (rel {rel:.2e}); \
         max |θ − θ₀cos ω₀t|/θ₀ = {worst:.2e}"
    );
    assert!(rel.abs() < FREQUENCY_REL_TOL, "{rel:e}");
    assert!(worst < PITCH_REL_TOL, "{worst:e}");
}

/// Adding `C_mqs`: `θ̈ = (q∞SD/I_yy)[C_mα θ + C_mqs (D/2V) θ̇]` exactly (constant V, `q = θ̇` in the
/// plane), so `θ = e^{σt}[θ₀ cos ω_d t − (σθ₀/ω_d) sin ω_d t]` with `σ = q∞ S D² C_mqs / (4 V I_yy)`
/// and `ω_d² = ω₀² − σ²`. σ is measured from the logarithmic decrement of the extrema of θ.
#[test]
fn planar_pitching_damping() {
    let case = Pitching {
        ctx: FlightContext::new(&capsule_body(), &air(), 0.0),
        speed_m_s: 900.0,
        cm_alpha: -0.12,
        cmqs: -1.0,
    };
    let theta0 = 0.5f64.to_radians();
    let [t, th, q, qd] = pitching_run(&case, theta0, 6.0);
    let (sigma, wd) = (case.sigma(), case.omega_d());
    // Extrema of θ are the zeros of q; same-sign extrema are one damped period apart.
    let ext = hermite_roots(&t, &q, &qd);
    let heights: Vec<f64> = ext.iter().map(|&te| hermite_at(&t, &th, &q, te)).collect();
    assert!(ext.len() >= 10, "{} extrema", ext.len());
    let n = ext.len() - 1;
    let n_even = n - n % 2;
    let measured_sigma = (heights[n_even] / heights[0]).ln() / (ext[n_even] - ext[0]);
    let measured_wd = std::f64::consts::PI * n as f64 / (ext[n] - ext[0]);
    let worst = t
        .iter()
        .zip(&th)
        .map(|(&t, &th)| {
            let (s, c) = (wd * t).sin_cos();
            let expect = (sigma * t).exp() * theta0 * (c - sigma / wd * s);
            (th - expect).abs() / theta0
        })
        .fold(0.0, f64::max);
    let rel_sigma = (measured_sigma - sigma) / sigma;
    let rel_wd = (measured_wd - wd) / wd;
    println!(
        "damped pitching: σ = {sigma:.6}/s measured {measured_sigma:.6}/s (rel {rel_sigma:.2e}); \
         ω_d rel {rel_wd:.2e}; max pointwise {worst:.2e} of θ₀"
    );
    assert!(sigma < 0.0, "C_mqs < 0 must damp");
    assert!(rel_sigma.abs() < DECAY_REL_TOL, "{rel_sigma:e}");
    assert!(rel_wd.abs() < FREQUENCY_REL_TOL, "{rel_wd:e}");
    assert!(worst < PITCH_REL_TOL, "{worst:e}");
}

// ---------------------------------------------------------------------------------------------
// Drag-only flight
// ---------------------------------------------------------------------------------------------

/// Speed at a station: integration error (~1e-10 relative) plus the crossing location
/// (|ΔX| < 1e-10 m, i.e. ΔV/V < 1e-12); measured 4e-12; 1e-8 relative leaves margin.
const DRAG_SPEED_REL_TOL: f64 = 1e-8;
/// Crossing time, relative: same integration error (measured 1e-11); 1e-8 leaves margin.
const DRAG_TIME_REL_TOL: f64 = 1e-8;

/// Only `C_A` (constant), g = 0, zero incidence: `m dV/dt = −½ρV² S C_A`, so with `dx = V dt`
/// `V(x) = V₀ exp(−k x)`, `k = ρ S C_A / (2m)`, and `t(x) = (e^{kx} − 1)/(k V₀)`.
#[test]
fn drag_only_flight() {
    let ctx = FlightContext::new(&capsule_body(), &air(), 0.0);
    let ca = 1.55;
    let aero = model(&[(Coefficient::CA, 0, ca)]);
    let v0 = 900.0;
    let y0 = state([0.0; 3], [v0, 0.0, 0.0], [0.0; 3], [0.0; 3]);
    let k = ctx.density_kg_m3 * ctx.area_m2 * ca / (2.0 * ctx.mass_kg);
    let xs: Vec<f64> = (1..=8).map(|i| 25.0 * i as f64).collect();
    let cr = crossings(
        &ctx,
        &aero,
        0.0,
        y0,
        &xs,
        2.0,
        IntegratorSettings::default(),
    )
    .unwrap();
    let (mut dv, mut dt) = (0.0f64, 0.0f64);
    for (&x, (t, y)) in xs.iter().zip(&cr) {
        let v = norm([y[3], y[4], y[5]]);
        let v_exact = v0 * (-k * x).exp();
        let t_exact = ((k * x).exp() - 1.0) / (k * v0);
        dv = dv.max((v - v_exact).abs() / v_exact);
        dt = dt.max((t - t_exact).abs() / t_exact);
        assert_eq!(&y[1..3], &[0.0, 0.0]);
    }
    println!(
        "drag only: k = {k:.4e} 1/m, V(200 m)/V₀ = {:.4}; max rel ΔV {dv:.2e}, Δt {dt:.2e}",
        (-k * 200.0).exp()
    );
    assert!(dv < DRAG_SPEED_REL_TOL, "{dv:e}");
    assert!(dt < DRAG_TIME_REL_TOL, "{dt:e}");
}

// ---------------------------------------------------------------------------------------------
// Signs of the coefficients (conventions.md §3)
// ---------------------------------------------------------------------------------------------

/// Level flight along X at 900 m/s with attitude `euler` (roll, pitch, yaw; rad) and body rates.
fn sign_case(
    terms: &[(Coefficient, u32, f64)],
    euler: [f64; 3],
    rates: [f64; 3],
) -> StateVector<f64> {
    let ctx = FlightContext::new(&capsule_body(), &air(), 0.0);
    let y = state([0.0; 3], [900.0, 0.0, 0.0], euler, rates);
    derivative(&y, &ctx, &model(terms))
}

/// Static stability, normal force, damping: the signs the conventions promise.
#[test]
fn coefficient_signs() {
    let up = 2f64.to_radians();
    // C_mα < 0, nose up relative to the velocity (α > 0): nose-down pitching acceleration.
    let d = sign_case(&[(Coefficient::Cm, 1, -0.12)], [0.0, up, 0.0], [0.0; 3]);
    assert!(d[11] < 0.0, "q̇ = {}", d[11]);
    assert_eq!(d[12], 0.0);
    // Nose right (ψ > 0, sideslip): the stable moment turns the nose back left, ṙ < 0.
    let d = sign_case(&[(Coefficient::Cm, 1, -0.12)], [0.0, 0.0, up], [0.0; 3]);
    assert!(d[12] < 0.0, "ṙ = {}", d[12]);
    // C_N > 0 at α > 0: force along −z body, i.e. lift up (−Z in the range frame) when nose-up.
    let d = sign_case(&[(Coefficient::CN, 1, 0.25)], [0.0, up, 0.0], [0.0; 3]);
    assert!(d[5] < 0.0, "Z̈ = {}", d[5]);
    // Nose right: side force to the right (+Y).
    let d = sign_case(&[(Coefficient::CN, 1, 0.25)], [0.0, 0.0, up], [0.0; 3]);
    assert!(d[4] > 0.0, "Ÿ = {}", d[4]);
    // C_A > 0 is drag.
    let d = sign_case(&[(Coefficient::CA, 0, 1.0)], [0.0; 3], [0.0; 3]);
    assert!(d[3] < 0.0, "Ẍ = {}", d[3]);
    // C_mqs < 0 opposes q and r.
    let d = sign_case(
        &[(Coefficient::Cmqs, 0, -5.0)],
        [0.0; 3],
        [0.0, 10.0, -10.0],
    );
    assert!(d[11] < 0.0 && d[12] > 0.0, "q̇ = {}, ṙ = {}", d[11], d[12]);
    // C_lp < 0 opposes p.
    let d = sign_case(&[(Coefficient::Clp, 0, -0.02)], [0.0; 3], [100.0, 0.0, 0.0]);
    assert!(d[10] < 0.0, "ṗ = {}", d[10]);
    // C_l0 > 0 drives positive roll.
    let d = sign_case(&[(Coefficient::Cl0, 0, 0.01)], [0.0; 3], [0.0; 3]);
    assert!(d[10] > 0.0, "ṗ = {}", d[10]);
}
