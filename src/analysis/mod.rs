//! Analysis of a fitted flight: the dense fitted trajectory with its flow angles, the flow angles of
//! the measured attitudes, the amplitude envelope of the angle of attack ([`envelope`]), the one
//! evaluator of fitted coefficients with their σ ([`coefficients`]) and the dynamic stability of
//! the fitted model ([`stability`]).
//!
//! Flow angles follow conventions.md §2: body air-relative velocity `(u, v, w)`,
//! `α_t = atan2(√(v² + w²), u)`, `α = atan2(w, u)`, `β = asin(v/V)` (still air).
//!
//! A station measures the attitude but not the velocity. The *measured* flow angles of a station
//! combine the measured pitch and yaw (and the measured roll, else the model's) with the **fitted**
//! velocity at the station time: they are what the shadowgraphs say about incidence once the flight
//! path is known, the quantity plotted against the fitted α_t in the range literature (e.g. Murphy,
//! *Free Flight Motion of Symmetric Missiles*, BRL Report 1216, 1963, §2).

pub mod coefficients;
pub mod envelope;
pub mod slender;
pub mod stability;

use crate::input::{Channel, Observation};
use crate::physics::eom::{flow_angles, FlowAngles};
use crate::physics::frames::{euler_from_quat, quat_from_euler};
use crate::physics::{AeroModel, FlightContext, StateVector};
use crate::simulate::{propagate, IntegratorSettings, SimError};

/// The fitted flight at one time: position, attitude and flow quantities (SI, radians).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlightSample {
    /// Time, s.
    pub t_s: f64,
    /// Range-frame position `[X, Y, Z]`, m.
    pub position_m: [f64; 3],
    /// Z-Y-X Euler angles `(roll, pitch, yaw)`, rad.
    pub euler_rad: (f64, f64, f64),
    /// Air speed, m/s.
    pub speed_m_s: f64,
    /// Mach number.
    pub mach: f64,
    /// Total angle of attack α_t, rad.
    pub alpha_t_rad: f64,
    /// Pitch-plane angle of attack α, rad.
    pub alpha_rad: f64,
    /// Sideslip β, rad.
    pub beta_rad: f64,
    /// Angle of attack in the fixed plane (non-rolling frame), rad: see [`fixed_plane_angles`].
    pub alpha_fp_rad: f64,
    /// Sideslip in the fixed plane (non-rolling frame), rad.
    pub beta_fp_rad: f64,
}

/// Angle of attack and sideslip `(α̃, β̃)` in the fixed plane: the frame whose x axis is the body
/// axis and whose y axis stays horizontal, `ỹ = Ẑ × x̂ / |Ẑ × x̂|`, `z̃ = x̂ × ỹ` (Murphy's
/// fixed-plane coordinates, *Free Flight Motion of Symmetric Missiles*, BRL Report 1216, 1963).
/// They do not turn with the roll, so a spinning body's yaw-plane trace shows its epicyclic arms
/// rather than the roll; for an unrolled body they are its α and β (`ỹ` is then the body y axis).
/// `q` is the body-to-range quaternion, `v_r_m_s` the range-frame velocity. For a body axis within
/// [`VERTICAL_AXIS_TOL`] of the vertical the horizontal is undefined and the body's own y axis is
/// used.
pub fn fixed_plane_angles(q: &[f64; 4], v_r_m_s: &[f64; 3]) -> (f64, f64) {
    let m = crate::physics::frames::dcm(&crate::physics::frames::normalize(*q));
    let x = [m[0][0], m[1][0], m[2][0]];
    let h = (x[0] * x[0] + x[1] * x[1]).sqrt();
    let y = if h > VERTICAL_AXIS_TOL {
        [-x[1] / h, x[0] / h, 0.0]
    } else {
        [m[0][1], m[1][1], m[2][1]]
    };
    let z = [
        x[1] * y[2] - x[2] * y[1],
        x[2] * y[0] - x[0] * y[2],
        x[0] * y[1] - x[1] * y[0],
    ];
    let dot = |a: &[f64; 3]| a[0] * v_r_m_s[0] + a[1] * v_r_m_s[1] + a[2] * v_r_m_s[2];
    let (u, v, w) = (dot(&x), dot(&y), dot(&z));
    let speed = (u * u + v * v + w * w).sqrt().max(f64::MIN_POSITIVE);
    (w.atan2(u), (v / speed).clamp(-1.0, 1.0).asin())
}

/// Horizontal length of the unit body axis below which it counts as vertical (the fixed plane's
/// horizontal axis is undefined): 1e-9, far from any ballistic-range attitude.
pub const VERTICAL_AXIS_TOL: f64 = 1e-9;

impl FlightSample {
    /// The sample of state `y` at time `t_s`.
    pub fn of_state(t_s: f64, y: &StateVector<f64>, ctx: &FlightContext) -> Self {
        let f = flow_angles(y, ctx);
        let (alpha_fp_rad, beta_fp_rad) =
            fixed_plane_angles(&[y[6], y[7], y[8], y[9]], &[y[3], y[4], y[5]]);
        FlightSample {
            t_s,
            position_m: [y[0], y[1], y[2]],
            euler_rad: euler_from_quat(&[y[6], y[7], y[8], y[9]]),
            speed_m_s: f.speed_m_s,
            mach: f.mach,
            alpha_t_rad: f.alpha_t_rad,
            alpha_rad: f.alpha_rad,
            beta_rad: f.beta_rad,
            alpha_fp_rad,
            beta_fp_rad,
        }
    }
}

/// A fitted trajectory sampled on a time grid, with the states themselves.
#[derive(Debug, Clone)]
pub struct SampledFlight {
    /// The samples, in time order.
    pub samples: Vec<FlightSample>,
    /// The states at the sample times (13-vectors, conventions.md §4).
    pub states: Vec<StateVector<f64>>,
}

/// Simulate from `(t0_s, y0)` and sample at `times_s` (non-decreasing, ≥ `t0_s`).
pub fn sample_flight(
    ctx: &FlightContext,
    aero: &AeroModel,
    t0_s: f64,
    y0: StateVector<f64>,
    times_s: &[f64],
) -> Result<SampledFlight, SimError> {
    let p = propagate(ctx, aero, t0_s, y0, times_s, IntegratorSettings::default())?;
    let samples = times_s
        .iter()
        .zip(&p.states)
        .map(|(&t, y)| FlightSample::of_state(t, y, ctx))
        .collect();
    Ok(SampledFlight {
        samples,
        states: p.states,
    })
}

/// A uniform time grid of `n ≥ 2` points from `t0_s` to `t1_s` inclusive.
pub fn time_grid(t0_s: f64, t1_s: f64, n: usize) -> Vec<f64> {
    let n = n.max(2);
    let dt = (t1_s - t0_s) / (n - 1) as f64;
    (0..n)
        .map(|i| {
            if i + 1 == n {
                t1_s
            } else {
                t0_s + dt * i as f64
            }
        })
        .collect()
}

/// Flow angles of a station's measured attitude with the model velocity at the station time.
///
/// `model` is the fitted state at the observation's time. The attitude is
/// `quat_from_euler(φ, θ_meas, ψ_meas)` with φ the measured roll if there is one, else the model's.
/// `None` when pitch or yaw was not measured.
pub fn measured_flow_angles(
    obs: &Observation,
    model: &StateVector<f64>,
    ctx: &FlightContext,
) -> Option<FlowAngles<f64>> {
    let pitch = obs.get(Channel::Pitch)?;
    let yaw = obs.get(Channel::Yaw)?;
    let roll = obs
        .get(Channel::Roll)
        .unwrap_or_else(|| euler_from_quat(&[model[6], model[7], model[8], model[9]]).0);
    let q = quat_from_euler(roll, pitch, yaw);
    let mut y = *model;
    y[6..10].copy_from_slice(&q);
    Some(flow_angles(&y, ctx))
}

/// Fixed-plane angles `(α̃, β̃)` of a station's measured attitude with the model velocity
/// ([`fixed_plane_angles`]: roll does not enter); `None` when pitch or yaw was not measured.
pub fn measured_fixed_plane_angles(
    obs: &Observation,
    model: &StateVector<f64>,
) -> Option<(f64, f64)> {
    let q = quat_from_euler(0.0, obs.get(Channel::Pitch)?, obs.get(Channel::Yaw)?);
    Some(fixed_plane_angles(&q, &[model[3], model[4], model[5]]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::{Atmosphere, BodyProperties};

    #[test]
    fn fixed_plane_angles_ignore_roll_and_match_body_angles_unrolled() {
        let v = [900.0, 3.0, -5.0];
        for (pitch, yaw) in [(0.02, -0.01), (-0.05, 0.03), (0.3, 1.2)] {
            let q0 = quat_from_euler(0.0, pitch, yaw);
            let (a0, b0) = fixed_plane_angles(&q0, &v);
            // Unrolled: the body's own α and β.
            let mut y = [0.0; 13];
            y[3..6].copy_from_slice(&v);
            y[6..10].copy_from_slice(&q0);
            let f = flow_angles(&y, &ctx());
            assert!((a0 - f.alpha_rad).abs() < 1e-12 && (b0 - f.beta_rad).abs() < 1e-12);
            // Any roll: the same fixed-plane angles, while the body's α, β turn.
            for roll in [0.7, 2.0, -2.9] {
                let (a, b) = fixed_plane_angles(&quat_from_euler(roll, pitch, yaw), &v);
                assert!(
                    (a - a0).abs() < 1e-12 && (b - b0).abs() < 1e-12,
                    "roll {roll}"
                );
            }
        }
    }

    fn ctx() -> FlightContext {
        let body = BodyProperties {
            mass_kg: 1.0,
            diameter_m: 0.03,
            ixx_kg_m2: 1e-4,
            iyy_kg_m2: 1e-3,
            izz_kg_m2: 1e-3,
            products_kg_m2: [0.0; 3],
            xcg_m: None,
        };
        FlightContext::new(&body, &Atmosphere::dry_air(101_325.0, 288.15), 9.80665)
    }

    /// Level flight along X with the nose raised by θ: the body sees the air from below, `w > 0`,
    /// so `α = α_t = θ` and `β = 0`.
    #[test]
    fn measured_angles_of_a_pitched_body_in_level_flight() {
        let ctx = ctx();
        let mut y = [0.0; 13];
        y[3] = 800.0;
        y[6] = 1.0;
        let theta = 3f64.to_radians();
        let obs = Observation {
            station: "S1".into(),
            t_s: 0.0,
            values: [None, None, None, Some(theta), Some(0.0), None],
            sigma: [1e-3, 1e-3, 1e-3, 1e-3, 1e-3, 1e-3],
            line: 2,
            alternate_branch: false,
        };
        let f = measured_flow_angles(&obs, &y, &ctx).unwrap();
        // Tolerance: pure rotation, exact up to rounding.
        assert!((f.alpha_t_rad - theta).abs() < 1e-12);
        // Nose up with level velocity: the velocity has a body +z component, α = +θ.
        assert!((f.alpha_rad - theta).abs() < 1e-12);
        assert!(f.beta_rad.abs() < 1e-12);
        let no_yaw = Observation {
            values: [None, None, None, Some(theta), None, None],
            ..obs
        };
        assert!(measured_flow_angles(&no_yaw, &y, &ctx).is_none());
    }

    #[test]
    fn grid_ends_exactly() {
        let g = time_grid(0.1, 0.7, 7);
        assert_eq!(g.len(), 7);
        assert_eq!(g[0], 0.1);
        assert_eq!(g[6], 0.7);
    }
}
