//! Rigid-body 6-DoF equations of motion (conventions.md §3–4).
//!
//! State vector (range frame R, body frame B), `STATE_LEN = 13`:
//! `[X, Y, Z, Ẋ, Ẏ, Ż, q_w, q_x, q_y, q_z, p, q, r]`, the quaternion body-to-range.
//!
//! ```text
//! dr/dt = v_R
//! m dv_R/dt = C_RB F_B + m g_R,                g_R = (0, 0, g)
//! dq/dt = ½ q ⊗ (0, ω_B)
//! I dω_B/dt = M_B − ω_B × (I ω_B)
//! F_B = q∞ S [−C_A e_x − C_N e_c]
//! M_B = q∞ S D [(C_l0 + C_lp p̂) e_x + C_m (0, c_z, −c_y) + C_np p̂ e_c + C_mqs (0, q̂, r̂)]
//! ```
//! Euler's rigid-body equations as in Stevens, Lewis & Johnson, *Aircraft Control and Simulation*,
//! 3rd ed., eq. 1.7-3 and §1.8; quaternion kinematics eq. 1.8-15. Still air: the air-relative
//! velocity is the inertial one.
//!
//! For an axisymmetric body ([`FlightContext::is_axisymmetric`]) the same motion is also written in
//! the non-rolling frame ([`derivative_nonrolling`], a 14-state with the roll angle φ), where the
//! attitude and the transverse rates do not turn with the spin; the integrator uses that form and
//! converts to and from the body-frame state above at its inputs and outputs
//! ([`nonrolling_from_body`], [`body_from_nonrolling`]).

use super::aero::{AeroModel, Coefficient};
use super::atmosphere::Atmosphere;
use super::body::BodyProperties;
use super::frames::{dcm, mat_t_vec, mat_vec};
use super::scalar::{c, Scalar};

/// Length of the state vector.
pub const STATE_LEN: usize = 13;

/// A state vector over scalar `T`.
pub type StateVector<T> = [T; STATE_LEN];

/// Cross-flow regularisation: `√(v² + w²)` is taken as `√(v² + w² + (ε V)²)` with this ε, so that
/// α_t and `e_c` stay differentiable at exactly zero incidence. The bias in α_t is below 1e-12 rad.
pub const CROSSFLOW_REGULARISATION: f64 = 1e-12;

/// Everything the right-hand side needs that is not state or aerodynamics (SI, f64).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlightContext {
    /// Air density, kg/m³.
    pub density_kg_m3: f64,
    /// Speed of sound, m/s.
    pub speed_of_sound_m_s: f64,
    /// Dynamic viscosity, Pa s (for Reynolds numbers).
    pub viscosity_pa_s: f64,
    /// Reference diameter D, m.
    pub diameter_m: f64,
    /// Reference area S, m².
    pub area_m2: f64,
    /// Mass, kg.
    pub mass_kg: f64,
    /// Inertia tensor, kg m².
    pub inertia: [[f64; 3]; 3],
    /// Its inverse.
    pub inertia_inv: [[f64; 3]; 3],
    /// Gravitational acceleration (down, +Z), m/s².
    pub gravity_m_s2: f64,
}

fn invert3(m: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
        - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
    let inv_det = 1.0 / det;
    let mut o = [[0.0; 3]; 3];
    o[0][0] = (m[1][1] * m[2][2] - m[1][2] * m[2][1]) * inv_det;
    o[0][1] = (m[0][2] * m[2][1] - m[0][1] * m[2][2]) * inv_det;
    o[0][2] = (m[0][1] * m[1][2] - m[0][2] * m[1][1]) * inv_det;
    o[1][0] = (m[1][2] * m[2][0] - m[1][0] * m[2][2]) * inv_det;
    o[1][1] = (m[0][0] * m[2][2] - m[0][2] * m[2][0]) * inv_det;
    o[1][2] = (m[0][2] * m[1][0] - m[0][0] * m[1][2]) * inv_det;
    o[2][0] = (m[1][0] * m[2][1] - m[1][1] * m[2][0]) * inv_det;
    o[2][1] = (m[0][1] * m[2][0] - m[0][0] * m[2][1]) * inv_det;
    o[2][2] = (m[0][0] * m[1][1] - m[0][1] * m[1][0]) * inv_det;
    o
}

impl FlightContext {
    /// Build the context of a body flying in an atmosphere under gravity `g`.
    pub fn new(body: &BodyProperties, atmosphere: &Atmosphere, gravity_m_s2: f64) -> Self {
        let air = atmosphere.properties();
        let inertia = body.inertia();
        FlightContext {
            density_kg_m3: air.density_kg_m3,
            speed_of_sound_m_s: air.speed_of_sound_m_s,
            viscosity_pa_s: air.viscosity_pa_s,
            diameter_m: body.diameter_m,
            area_m2: body.reference_area_m2(),
            mass_kg: body.mass_kg,
            inertia,
            inertia_inv: invert3(&inertia),
            gravity_m_s2,
        }
    }

    /// Reynolds number based on diameter at speed `v_m_s`.
    pub fn reynolds(&self, v_m_s: f64) -> f64 {
        self.density_kg_m3 * v_m_s * self.diameter_m / self.viscosity_pa_s
    }
}

/// Flow quantities at one state (for plots and analysis).
#[derive(Debug, Clone, Copy)]
pub struct FlowAngles<T> {
    /// Air speed V, m/s.
    pub speed_m_s: T,
    /// Mach number.
    pub mach: T,
    /// Total angle of attack α_t, rad.
    pub alpha_t_rad: T,
    /// Pitch-plane angle of attack α = atan2(w, u), rad.
    pub alpha_rad: T,
    /// Sideslip β = asin(v/V), rad.
    pub beta_rad: T,
}

/// Flow angles of a state (conventions.md §2).
pub fn flow_angles<T: Scalar>(y: &StateVector<T>, ctx: &FlightContext) -> FlowAngles<T> {
    let q = super::frames::normalize([y[6], y[7], y[8], y[9]]);
    let m = dcm(&q);
    let [u, v, w] = mat_t_vec(&m, &[y[3], y[4], y[5]]);
    let speed = (u * u + v * v + w * w).sqrt();
    let s = (v * v + w * w).sqrt();
    FlowAngles {
        speed_m_s: speed,
        mach: speed / ctx.speed_of_sound_m_s,
        alpha_t_rad: s.atan2(u),
        alpha_rad: w.atan2(u),
        beta_rad: (v / speed).asin(),
    }
}

/// Translational acceleration (range frame) and aerodynamic moment about the CG, in the axes of a
/// frame F whose x axis is the body axis: `q_f` is the F-to-range quaternion (any norm), `v_r` the
/// range-frame velocity and `(p, q, r)` the body angular velocity in F axes. With F = B this is the
/// contract's model (conventions.md §3); because the model depends only on α_t, the cross-flow
/// direction and the transverse rates, it is covariant under a rotation about x, so F may be any
/// frame rolled about the body axis (the non-rolling frame of [`derivative_nonrolling`]).
#[inline(always)]
fn loads<T: Scalar>(
    q_f: [T; 4],
    v_r: [T; 3],
    (p, q, r): (T, T, T),
    ctx: &FlightContext,
    aero: &AeroModel<T>,
) -> ([T; 3], [T; 3]) {
    let qn = super::frames::normalize(q_f);
    let m = dcm(&qn);
    let [u, v, w] = mat_t_vec(&m, &v_r);
    let v2 = u * u + v * v + w * w;
    let speed = v2.sqrt();
    let reg = CROSSFLOW_REGULARISATION * CROSSFLOW_REGULARISATION;
    let s = (v * v + w * w + v2 * reg).sqrt();
    let alpha_t = s.atan2(u);
    let (cy, cz) = (v / s, w / s);
    let mach = speed / ctx.speed_of_sound_m_s;
    let coef = aero.evaluate(alpha_t, mach);
    let qs = v2 * (0.5 * ctx.density_kg_m3 * ctx.area_m2);
    let qsd = qs * ctx.diameter_m;

    // Force, F axes.
    let ca = coef.get(Coefficient::CA);
    let cn = coef.get(Coefficient::CN);
    let f_b = [-(qs * ca), -(qs * cn * cy), -(qs * cn * cz)];
    let f_r = mat_vec(&m, &f_b);
    let inv_m = 1.0 / ctx.mass_kg;
    let accel = [
        f_r[0] * inv_m,
        f_r[1] * inv_m,
        f_r[2] * inv_m + c::<T>(ctx.gravity_m_s2),
    ];

    // Moment, F axes.
    let k = ctx.diameter_m * 0.5;
    let inv_v = speed.recip();
    let (ph, qh, rh) = (p * inv_v * k, q * inv_v * k, r * inv_v * k);
    let cm = coef.get(Coefficient::Cm);
    let cmqs = coef.get(Coefficient::Cmqs);
    let cnp_p = coef.get(Coefficient::Cnp) * ph;
    let m_b = [
        qsd * (coef.get(Coefficient::Cl0) + coef.get(Coefficient::Clp) * ph),
        qsd * (cm * cz + cnp_p * cy + cmqs * qh),
        qsd * (-(cm * cy) + cnp_p * cz + cmqs * rh),
    ];
    (accel, m_b)
}

/// Right-hand side `dy/dt` of the equations of motion.
#[inline]
pub fn derivative<T: Scalar>(
    y: &StateVector<T>,
    ctx: &FlightContext,
    aero: &AeroModel<T>,
) -> StateVector<T> {
    let (p, q, r) = (y[10], y[11], y[12]);
    let (accel, m_b) = loads(
        [y[6], y[7], y[8], y[9]],
        [y[3], y[4], y[5]],
        (p, q, r),
        ctx,
        aero,
    );

    // Euler's equations: I ω̇ = M − ω × (I ω).
    let i = &ctx.inertia;
    let iw = [
        p * i[0][0] + q * i[0][1] + r * i[0][2],
        p * i[1][0] + q * i[1][1] + r * i[1][2],
        p * i[2][0] + q * i[2][1] + r * i[2][2],
    ];
    let gyro = [
        q * iw[2] - r * iw[1],
        r * iw[0] - p * iw[2],
        p * iw[1] - q * iw[0],
    ];
    let rhs = [m_b[0] - gyro[0], m_b[1] - gyro[1], m_b[2] - gyro[2]];
    let ii = &ctx.inertia_inv;
    let wdot = [
        rhs[0] * ii[0][0] + rhs[1] * ii[0][1] + rhs[2] * ii[0][2],
        rhs[0] * ii[1][0] + rhs[1] * ii[1][1] + rhs[2] * ii[1][2],
        rhs[0] * ii[2][0] + rhs[1] * ii[2][1] + rhs[2] * ii[2][2],
    ];

    // Quaternion kinematics on the state's own quaternion: q̇ = ½ q ⊗ (0, ω).
    let (qw, qx, qy, qz) = (y[6], y[7], y[8], y[9]);
    let half: f64 = 0.5;
    [
        y[3],
        y[4],
        y[5],
        accel[0],
        accel[1],
        accel[2],
        (-(qx * p) - qy * q - qz * r) * half,
        (qw * p + qy * r - qz * q) * half,
        (qw * q + qz * p - qx * r) * half,
        (qw * r + qx * q - qy * p) * half,
        wdot[0],
        wdot[1],
        wdot[2],
    ]
}

/// Largest relative asymmetry of the inertia tensor, `|I_yy − I_zz|` and each `|I_xy|, |I_xz|,
/// |I_yz|` over `I_yy`, for which a body counts as axisymmetric (and is integrated in the
/// non-rolling frame). 1e-12 admits only the rounding of inertias written to and read back from a
/// file (shot files give `izz` equal to `iyy` unless stated); the neglected asymmetry then acts on
/// the rates at a relative level 100× below the integrator's local tolerance (1e-10), so the two
/// formulations describe the same motion. Anything larger is a real asymmetry: body frame.
pub const AXISYMMETRY_TOLERANCE: f64 = 1e-12;

/// The form in which the equations of motion are integrated (the output is the body-frame state
/// either way).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Formulation {
    /// The body-frame 13-state of [`derivative`]: any inertia tensor.
    #[default]
    Body,
    /// The non-rolling-frame 14-state of [`derivative_nonrolling`]: axisymmetric bodies only.
    NonRolling,
}

impl FlightContext {
    /// Whether the inertia tensor is axisymmetric about the body x axis within
    /// [`AXISYMMETRY_TOLERANCE`] (`I_yy = I_zz`, no products of inertia).
    pub fn is_axisymmetric(&self) -> bool {
        let i = &self.inertia;
        let scale = AXISYMMETRY_TOLERANCE * i[1][1].abs();
        (i[1][1] - i[2][2]).abs() <= scale
            && i[0][1].abs() <= scale
            && i[0][2].abs() <= scale
            && i[1][2].abs() <= scale
            && i[1][0].abs() <= scale
            && i[2][0].abs() <= scale
            && i[2][1].abs() <= scale
    }

    /// The formulation the integrator uses by default: non-rolling for an axisymmetric body (its
    /// steps are set by the epicyclic arms, not by the spin), body frame otherwise.
    pub fn formulation(&self) -> Formulation {
        if self.is_axisymmetric() {
            Formulation::NonRolling
        } else {
            Formulation::Body
        }
    }
}

/// Length of the non-rolling-frame state.
pub const NONROLLING_STATE_LEN: usize = 14;

/// Index of the roll angle φ (body relative to the non-rolling frame, rad) in that state.
pub const NONROLLING_ROLL_INDEX: usize = 13;

/// A non-rolling-frame state over scalar `T`:
/// `[X, Y, Z, Ẋ, Ẏ, Ż, q̃_w, q̃_x, q̃_y, q̃_z, p, q̃, r̃, φ]`.
pub type NonRollingState<T> = [T; NONROLLING_STATE_LEN];

/// Right-hand side of the equations of motion of an axisymmetric body in the non-rolling frame N.
///
/// N has the body axis as its x axis and turns with the angular velocity `Ω = (0, q̃, r̃)` (N axes),
/// with no component along x; the body is N rolled about x by φ, `φ̇ = p`, so the body's angular
/// velocity in N axes is `(p, q̃, r̃)`. Its quaternion `q̃` (N-to-range) moves as
/// `dq̃/dt = ½ q̃ ⊗ (0, 0, q̃, r̃)`. For `I = diag(I_x, I_t, I_t)` the angular momentum in N axes is
/// `H = (I_x p, I_t q̃, I_t r̃)` and `dH/dt|_inertial = dH/dt|_N + Ω × H = M`, with
/// `Ω × H = (0, I_x p r̃, −I_x p q̃)`:
///
/// ```text
/// I_x ṗ  = L
/// I_t q̃̇ = M̃_y − I_x p r̃
/// I_t r̃̇ = M̃_z + I_x p q̃
/// ```
///
/// This is the fixed-plane (non-rolling) derivation of McCoy, *Modern Exterior Ballistics* (1999),
/// ch. 9, and of Murphy, *Free Flight Motion of Symmetric Missiles*, BRL Report 1216 (1963), whose
/// frame has the axial rate `−r tan θ` so that its y axis stays horizontal; here the same
/// derivation is done with the frame rate `Ω = (0, q̃, r̃)` (zero axial rate), which needs no Euler
/// angles and has no singularity. The force and the moments (L, M̃_y, M̃_z) are those of [`derivative`]
/// evaluated with the N-frame attitude and rates, which is exact because the aerodynamic model
/// depends only on α_t, the cross-flow direction and the transverse rates (covariant under roll).
/// Valid only when [`FlightContext::is_axisymmetric`]; `I_t` is the mean of `I_yy` and `I_zz`.
#[inline]
pub fn derivative_nonrolling<T: Scalar>(
    y: &NonRollingState<T>,
    ctx: &FlightContext,
    aero: &AeroModel<T>,
) -> NonRollingState<T> {
    let (p, q, r) = (y[10], y[11], y[12]);
    let (accel, m_n) = loads(
        [y[6], y[7], y[8], y[9]],
        [y[3], y[4], y[5]],
        (p, q, r),
        ctx,
        aero,
    );
    let i_x = ctx.inertia[0][0];
    let inv_ix = 1.0 / i_x;
    let inv_it = 2.0 / (ctx.inertia[1][1] + ctx.inertia[2][2]);
    let hx = p * i_x;
    let (qw, qx, qy, qz) = (y[6], y[7], y[8], y[9]);
    let half: f64 = 0.5;
    [
        y[3],
        y[4],
        y[5],
        accel[0],
        accel[1],
        accel[2],
        (-(qy * q) - qz * r) * half,
        (qy * r - qz * q) * half,
        (qw * q - qx * r) * half,
        (qw * r + qx * q) * half,
        m_n[0] * inv_ix,
        (m_n[1] - hx * r) * inv_it,
        (m_n[2] + hx * q) * inv_it,
        p,
    ]
}

/// The non-rolling state of a body-frame state with φ = 0: N coincides with B at that instant
/// (same quaternion, `(q̃, r̃) = (q, r)`).
pub fn nonrolling_from_body<T: Scalar>(y: &StateVector<T>) -> NonRollingState<T> {
    std::array::from_fn(|i| if i < STATE_LEN { y[i] } else { T::from(0.0) })
}

/// The body-frame state of a non-rolling state: `q_B = q̃ ⊗ (cos φ/2, sin φ/2, 0, 0)` and
/// `(q, r) = R_x(−φ)(q̃, r̃) = (q̃ cos φ + r̃ sin φ, −q̃ sin φ + r̃ cos φ)`.
pub fn body_from_nonrolling<T: Scalar>(z: &NonRollingState<T>) -> StateVector<T> {
    let phi = z[NONROLLING_ROLL_INDEX];
    let (sh, ch) = (phi * 0.5).sin_cos();
    let (s, co) = phi.sin_cos();
    let (aw, ax, ay, az) = (z[6], z[7], z[8], z[9]);
    let (qt, rt) = (z[11], z[12]);
    [
        z[0],
        z[1],
        z[2],
        z[3],
        z[4],
        z[5],
        aw * ch - ax * sh,
        aw * sh + ax * ch,
        ay * ch + az * sh,
        az * ch - ay * sh,
        z[10],
        qt * co + rt * s,
        -(qt * s) + rt * co,
    ]
}
