//! Still-air properties of the range's test gas (conventions.md §2).
//!
//! Ideal gas: `ρ = P/(R T)`, `a = sqrt(γ R T)`; viscosity by Sutherland's law
//! `μ = C₁ T^1.5 / (T + S)` (Sutherland 1893; White, *Viscous Fluid Flow*, 3rd ed., eq. 1-36a).
//! Humid air is treated as an ideal mixture of dry air and water vapour; the saturation pressure of
//! water is the Buck (1981) equation, *J. Appl. Meteor.* 20, 1527–1532.

use serde::{Deserialize, Serialize};

/// Gas constant of dry air, J/(kg K) (conventions.md §2).
pub const R_DRY_AIR_J_KG_K: f64 = 287.05;
/// Gas constant of water vapour, J/(kg K) (R̄/M_w = 8.31446/0.018015).
pub const R_WATER_VAPOUR_J_KG_K: f64 = 461.52;
/// Ratio of specific heats of water vapour (used only for humid-air mixtures).
pub const GAMMA_WATER_VAPOUR: f64 = 1.33;

/// A test gas: ideal gas constants and Sutherland's viscosity law.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Gas {
    /// Specific gas constant, J/(kg K).
    pub r_gas_j_kg_k: f64,
    /// Ratio of specific heats.
    pub gamma: f64,
    /// Sutherland constant C₁, kg/(m s K^0.5).
    pub sutherland_c1: f64,
    /// Sutherland temperature S, K.
    pub sutherland_s_k: f64,
}

impl Gas {
    /// Dry air per conventions.md §2.
    pub const DRY_AIR: Gas = Gas {
        r_gas_j_kg_k: R_DRY_AIR_J_KG_K,
        gamma: 1.4,
        sutherland_c1: 1.458e-6,
        sutherland_s_k: 110.4,
    };
}

impl Default for Gas {
    fn default() -> Self {
        Gas::DRY_AIR
    }
}

/// The still air of one shot.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Atmosphere {
    /// Static pressure, Pa.
    pub pressure_pa: f64,
    /// Static temperature, K.
    pub temperature_k: f64,
    /// Relative humidity 0..1 (applies to air only; `None` = dry).
    pub relative_humidity: Option<f64>,
    /// Test gas.
    pub gas: Gas,
}

/// Flow properties derived from an [`Atmosphere`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AirProperties {
    /// Density, kg/m³.
    pub density_kg_m3: f64,
    /// Speed of sound, m/s.
    pub speed_of_sound_m_s: f64,
    /// Dynamic viscosity, Pa s.
    pub viscosity_pa_s: f64,
}

/// Saturation vapour pressure of water over liquid water, Pa (Buck 1981, eq. 8, "e_w").
pub fn saturation_pressure_water_pa(temperature_k: f64) -> f64 {
    let t_c = temperature_k - 273.15;
    611.21 * ((18.678 - t_c / 234.5) * (t_c / (257.14 + t_c))).exp()
}

impl Atmosphere {
    /// Dry air at the given pressure and temperature.
    pub fn dry_air(pressure_pa: f64, temperature_k: f64) -> Self {
        Atmosphere {
            pressure_pa,
            temperature_k,
            relative_humidity: None,
            gas: Gas::DRY_AIR,
        }
    }

    /// Density, speed of sound and viscosity.
    ///
    /// With humidity, the mixture's gas constant is the mass-weighted mean and γ is that of the mixture
    /// of ideal gases from the mass-weighted specific heats; viscosity stays the dry value (the vapour
    /// changes μ by under 1 % at range conditions).
    pub fn properties(&self) -> AirProperties {
        let t = self.temperature_k;
        let mu = self.gas.sutherland_c1 * t.powf(1.5) / (t + self.gas.sutherland_s_k);
        let (rho, a) = match self.relative_humidity {
            Some(rh) if rh > 0.0 => {
                let p_v = (rh * saturation_pressure_water_pa(t)).min(self.pressure_pa);
                let p_d = self.pressure_pa - p_v;
                let rho_d = p_d / (self.gas.r_gas_j_kg_k * t);
                let rho_v = p_v / (R_WATER_VAPOUR_J_KG_K * t);
                let rho = rho_d + rho_v;
                let (y_d, y_v) = (rho_d / rho, rho_v / rho);
                let r_mix = y_d * self.gas.r_gas_j_kg_k + y_v * R_WATER_VAPOUR_J_KG_K;
                let cp = |r: f64, g: f64| g * r / (g - 1.0);
                let cp_mix = y_d * cp(self.gas.r_gas_j_kg_k, self.gas.gamma)
                    + y_v * cp(R_WATER_VAPOUR_J_KG_K, GAMMA_WATER_VAPOUR);
                let gamma_mix = cp_mix / (cp_mix - r_mix);
                (rho, (gamma_mix * r_mix * t).sqrt())
            }
            _ => (
                self.pressure_pa / (self.gas.r_gas_j_kg_k * t),
                (self.gas.gamma * self.gas.r_gas_j_kg_k * t).sqrt(),
            ),
        };
        AirProperties {
            density_kg_m3: rho,
            speed_of_sound_m_s: a,
            viscosity_pa_s: mu,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sea_level_dry_air() {
        let p = Atmosphere::dry_air(101325.0, 288.15).properties();
        // ISA sea level: ρ = 1.2250 kg/m³, a = 340.29 m/s, μ = 1.789e-5 Pa s (ISO 2533).
        assert!((p.density_kg_m3 - 1.2250).abs() < 5e-4);
        assert!((p.speed_of_sound_m_s - 340.29).abs() < 0.05);
        assert!((p.viscosity_pa_s - 1.789e-5).abs() < 1e-8);
    }

    #[test]
    fn humidity_lowers_density_raises_sound_speed() {
        let dry = Atmosphere::dry_air(101325.0, 303.15).properties();
        let mut wet = Atmosphere::dry_air(101325.0, 303.15);
        wet.relative_humidity = Some(1.0);
        let wet = wet.properties();
        assert!(wet.density_kg_m3 < dry.density_kg_m3);
        assert!(wet.speed_of_sound_m_s > dry.speed_of_sound_m_s);
        // Saturated air at 30 °C is about 1.4 % lighter than dry air at the same pressure.
        let rel = 1.0 - wet.density_kg_m3 / dry.density_kg_m3;
        assert!(rel > 0.010 && rel < 0.020, "{rel}");
    }
}
