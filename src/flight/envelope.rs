//! The energy-method amplitude envelope in decelerating flight and its delta-method band (the
//! equations are on the module page of [`super`]).

use super::sim::Trajectory;
use super::{FlightAero, Vehicle, ADIABATIC_LIMIT};
use crate::analysis::stability::{StabilityBody, StabilityModel};

/// One point of the predicted envelope.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct EnvelopePoint {
    /// Time from entry, s.
    pub t_s: f64,
    /// Mach number.
    pub mach: f64,
    /// Altitude, m.
    pub altitude_m: f64,
    /// Predicted amplitude, deg.
    pub amplitude_deg: f64,
    /// 1σ of ln A by the delta method (`None` without a covariance).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sigma_ln: Option<f64>,
}

/// The predicted envelope along a flight.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct EnergyEnvelope {
    /// Time from which the oscillation is adiabatic (`|ω̇|/ω² ≤` [`ADIABATIC_LIMIT`]), s.
    pub adiabatic_from_t_s: Option<f64>,
    /// The envelope from the first 6-DoF peak after that time to the stop.
    pub points: Vec<EnvelopePoint>,
}

/// The stability model of the source's terms with the flight vehicle's body.
pub fn vehicle_model(aero: &FlightAero, vehicle: &Vehicle) -> StabilityModel {
    StabilityModel {
        coefficients: aero.stability.model.coefficients.clone(),
        body: StabilityBody {
            mass_kg: vehicle.mass_kg,
            diameter_m: vehicle.diameter_m,
            iyy_kg_m2: vehicle.iyy_kg_m2,
        },
        density_kg_m3: aero.stability.model.density_kg_m3,
        about_rad: aero.stability.model.about_rad,
    }
}

/// `mach` held inside the model's Mach limits, as the flown model evaluates it.
pub fn clamp_mach(aero: &FlightAero, mach: f64) -> f64 {
    match aero.model.mach_limits {
        Some([lo, hi]) => mach.clamp(lo, hi),
        None => mach,
    }
}

/// The pitch frequency `ω = √(−ρV²SD C_mα/(2I_y))`, rad/s, at a trajectory point (`None` unless
/// statically stable there).
fn frequency(
    model: &StabilityModel,
    aero: &FlightAero,
    v: &Vehicle,
    rho: f64,
    speed: f64,
    mach: f64,
) -> Option<f64> {
    let cma = model.static_slope(clamp_mach(aero, mach));
    let w2 = -rho * speed * speed * v.area_m2() * v.diameter_m * cma / (2.0 * v.iyy_kg_m2);
    (w2 > 0.0).then(|| w2.sqrt())
}

/// The time from which the oscillation stays adiabatic to the stop, if it does.
pub fn adiabatic_from(traj: &Trajectory, aero: &FlightAero, vehicle: &Vehicle) -> Option<f64> {
    let model = vehicle_model(aero, vehicle);
    let w: Vec<Option<f64>> = traj
        .points
        .iter()
        .map(|p| frequency(&model, aero, vehicle, p.density_kg_m3, p.speed_m_s, p.mach))
        .collect();
    let mut from = None;
    for i in 1..traj.points.len() {
        let dt = traj.points[i].t_s - traj.points[i - 1].t_s;
        let ok = match (w[i - 1], w[i]) {
            (Some(a), Some(b)) if dt > 0.0 => ((b - a) / dt).abs() / (b * b) <= ADIABATIC_LIMIT,
            (Some(_), Some(_)) => true,
            _ => false,
        };
        match (ok, from) {
            (true, None) => from = Some(traj.points[i].t_s),
            (false, Some(_)) => from = None,
            _ => {}
        }
    }
    from
}

/// The energy-method envelope along `traj` from its first peak after the adiabatic point, with
/// the delta-method σ of ln A when the terms have a covariance.
pub fn energy_envelope(traj: &Trajectory, aero: &FlightAero, vehicle: &Vehicle) -> EnergyEnvelope {
    let model = vehicle_model(aero, vehicle);
    let Some(t_ad) = adiabatic_from(traj, aero, vehicle) else {
        return EnergyEnvelope::default();
    };
    let Some(peak) = traj.peaks.iter().find(|p| p.t_s >= t_ad) else {
        return EnergyEnvelope {
            adiabatic_from_t_s: Some(t_ad),
            points: vec![],
        };
    };
    let pts = &traj.points;
    let i0 = pts
        .iter()
        .position(|p| p.t_s >= peak.t_s)
        .unwrap_or(pts.len() - 1);
    let cov = &model.coefficients.covariance;
    let n = cov.nrows();
    let has_sigma = cov.iter().any(|v| *v != 0.0);
    let f_of = |p: &super::TrajectoryPoint| {
        p.speed_m_s * p.density_kg_m3 * vehicle.area_m2() / (4.0 * vehicle.mass_kg)
    };
    let b_of = |p: &super::TrajectoryPoint| {
        -0.25 * p.dln_rho_dt - 0.5 * p.gravity_along_m_s2 / p.speed_m_s
    };
    // State: (ln A, s_1 … s_n).
    let rate = |f: f64, b: f64, mach: f64, x: &[f64]| -> Vec<f64> {
        let a = x[0].exp();
        let m = clamp_mach(aero, mach);
        let mut out = Vec::with_capacity(n + 1);
        out.push(f * model.xi_value(a, m) + b);
        if has_sigma {
            let w = model.xi_weights(a, m);
            let dxi = model.dxi_da(a, m);
            for j in 0..n {
                out.push(f * (w[j] + a * dxi * x[1 + j]));
            }
        }
        out
    };
    let sigma_of = |x: &[f64]| -> Option<f64> {
        if !has_sigma {
            return None;
        }
        let s = nalgebra::DVector::from_column_slice(&x[1..]);
        Some((s.transpose() * cov * &s)[(0, 0)].max(0.0).sqrt())
    };
    let mut x = vec![0.0; if has_sigma { n + 1 } else { 1 }];
    x[0] = peak.alpha_t_rad.max(f64::MIN_POSITIVE).ln();
    let mut out = Vec::with_capacity(pts.len() - i0);
    let push = |out: &mut Vec<EnvelopePoint>, p: &super::TrajectoryPoint, x: &[f64]| {
        out.push(EnvelopePoint {
            t_s: p.t_s,
            mach: p.mach,
            altitude_m: p.altitude_m,
            amplitude_deg: x[0].exp().to_degrees(),
            sigma_ln: sigma_of(x),
        })
    };
    push(&mut out, &pts[i0], &x);
    for w in pts[i0..].windows(2) {
        let (p, q) = (&w[0], &w[1]);
        let h = q.t_s - p.t_s;
        if h <= 0.0 {
            continue;
        }
        let (f0, f1) = (f_of(p), f_of(q));
        let (b0, b1) = (b_of(p), b_of(q));
        let (fm, bm, mm) = (0.5 * (f0 + f1), 0.5 * (b0 + b1), 0.5 * (p.mach + q.mach));
        let add = |x: &[f64], k: &[f64], c: f64| -> Vec<f64> {
            x.iter().zip(k).map(|(a, b)| a + c * b).collect()
        };
        let k1 = rate(f0, b0, p.mach, &x);
        let k2 = rate(fm, bm, mm, &add(&x, &k1, 0.5 * h));
        let k3 = rate(fm, bm, mm, &add(&x, &k2, 0.5 * h));
        let k4 = rate(f1, b1, q.mach, &add(&x, &k3, h));
        for i in 0..x.len() {
            x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        push(&mut out, q, &x);
    }
    EnergyEnvelope {
        adiabatic_from_t_s: Some(t_ad),
        points: out,
    }
}
