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

/// Right-hand side `dy/dt` of the equations of motion.
#[inline]
pub fn derivative<T: Scalar>(
    y: &StateVector<T>,
    ctx: &FlightContext,
    aero: &AeroModel<T>,
) -> StateVector<T> {
    let qn = super::frames::normalize([y[6], y[7], y[8], y[9]]);
    let m = dcm(&qn);
    let v_r = [y[3], y[4], y[5]];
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

    // Force, body axes.
    let ca = coef.get(Coefficient::CA);
    let cn = coef.get(Coefficient::CN);
    let f_b = [-(qs * ca), -(qs * cn * cy), -(qs * cn * cz)];
    let f_r = mat_vec(&m, &f_b);
    let inv_m = 1.0 / ctx.mass_kg;

    // Moment, body axes.
    let (p, q, r) = (y[10], y[11], y[12]);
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
        f_r[0] * inv_m,
        f_r[1] * inv_m,
        f_r[2] * inv_m + c::<T>(ctx.gravity_m_s2),
        (-(qx * p) - qy * q - qz * r) * half,
        (qw * p + qy * r - qz * q) * half,
        (qw * q + qz * p - qx * r) * half,
        (qw * r + qx * q - qy * p) * half,
        wdot[0],
        wdot[1],
        wdot[2],
    ]
}
