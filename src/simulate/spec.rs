//! The simulation spec (`rangefit simulate SPEC.toml`) and the truth file it writes.
//!
//! A spec has the shape of the reference shots' `case` object (`tests/data/reference/*.truth.json`),
//! so the truth file of a simulated shot is its spec plus the noise-free rows.

use crate::physics::frames::quat_from_euler;
use crate::physics::{AeroModel, Coefficient, StateVector, Term};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Initial state of a flight in file units.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialStateFile {
    /// Time of the state, s.
    #[serde(default)]
    pub t_s: f64,
    /// CG position X, m.
    #[serde(default)]
    pub x_m: f64,
    /// CG position Y, m.
    #[serde(default)]
    pub y_m: f64,
    /// CG position Z, m.
    #[serde(default)]
    pub z_m: f64,
    /// Range-frame velocity X, m/s.
    pub vx_m_s: f64,
    /// Range-frame velocity Y, m/s.
    #[serde(default)]
    pub vy_m_s: f64,
    /// Range-frame velocity Z, m/s.
    #[serde(default)]
    pub vz_m_s: f64,
    /// Pitch θ, deg.
    #[serde(default)]
    pub pitch_deg: f64,
    /// Yaw ψ, deg.
    #[serde(default)]
    pub yaw_deg: f64,
    /// Roll φ, deg.
    #[serde(default)]
    pub roll_deg: f64,
    /// Body roll rate p, rad/s.
    #[serde(default)]
    pub p_rad_s: f64,
    /// Body pitch rate q, rad/s.
    #[serde(default)]
    pub q_rad_s: f64,
    /// Body yaw rate r, rad/s.
    #[serde(default)]
    pub r_rad_s: f64,
}

impl InitialStateFile {
    /// The state vector (SI, quaternion) of this initial state.
    pub fn state_vector(&self) -> StateVector<f64> {
        let q = quat_from_euler(
            self.roll_deg.to_radians(),
            self.pitch_deg.to_radians(),
            self.yaw_deg.to_radians(),
        );
        [
            self.x_m,
            self.y_m,
            self.z_m,
            self.vx_m_s,
            self.vy_m_s,
            self.vz_m_s,
            q[0],
            q[1],
            q[2],
            q[3],
            self.p_rad_s,
            self.q_rad_s,
            self.r_rad_s,
        ]
    }

    /// From a state vector at time `t_s`.
    pub fn from_state(t_s: f64, y: &StateVector<f64>) -> Self {
        let (roll, pitch, yaw) = crate::physics::frames::euler_from_quat(&[y[6], y[7], y[8], y[9]]);
        InitialStateFile {
            t_s,
            x_m: y[0],
            y_m: y[1],
            z_m: y[2],
            vx_m_s: y[3],
            vy_m_s: y[4],
            vz_m_s: y[5],
            pitch_deg: pitch.to_degrees(),
            yaw_deg: yaw.to_degrees(),
            roll_deg: roll.to_degrees(),
            p_rad_s: y[10],
            q_rad_s: y[11],
            r_rad_s: y[12],
        }
    }
}

/// Aerodynamic terms in file form: `{"Cm": [[value, alpha_power, mach_power], …], …}`.
pub type AeroTermsFile = BTreeMap<String, Vec<[f64; 3]>>;

/// Convert file-form terms into a model; the error names the bad key or exponent.
pub fn aero_from_file(terms: &AeroTermsFile, mach_ref: f64) -> Result<AeroModel, String> {
    let mut out = Vec::new();
    for (key, list) in terms {
        let coefficient = Coefficient::from_key(key).ok_or_else(|| {
            format!("unknown coefficient '{key}' (expected CA, CN, Cm, Cmqs, Clp, Cl0, Cnp)")
        })?;
        for [value, a, b] in list {
            let ok = |e: f64| (0.0..=9.0).contains(&e) && e.fract() == 0.0;
            if !ok(*a) || !ok(*b) || !value.is_finite() {
                return Err(format!(
                    "{key}: term [{value}, {a}, {b}]: exponents must be whole numbers 0..9 and the value finite"
                ));
            }
            out.push(Term {
                coefficient,
                alpha_power: *a as u32,
                mach_power: *b as u32,
                value: *value,
            });
        }
    }
    Ok(AeroModel {
        mach_ref,
        terms: out,
    })
}

/// Model to file-form terms.
pub fn aero_to_file(model: &AeroModel) -> AeroTermsFile {
    let mut m = AeroTermsFile::new();
    for t in &model.terms {
        m.entry(t.coefficient.key().to_string()).or_default().push([
            t.value,
            t.alpha_power as f64,
            t.mach_power as f64,
        ]);
    }
    m
}
