//! The checks of a simulation spec: every field that does not need the facility
//! ([`SimulationSpec::validate`]), and finding its facility ([`resolve_facility`]). Errors name
//! the spec file and the field.

use super::error::SynthError;
use super::spec::{aero_from_file, SimulationSpec};
use crate::input::facility::{find_facility, load_facility_at, FacilityLocation};
use crate::input::{Channel, Facility, InputError};

impl SimulationSpec {
    pub(crate) fn err(&self, field: impl Into<String>, message: impl Into<String>) -> SynthError {
        SynthError::Input(InputError::field(&self.display_path(), field, message))
    }

    /// Check every field that does not need the facility; errors name the spec file and field.
    pub fn validate(&self) -> Result<(), SynthError> {
        if self.id.trim().is_empty() {
            return Err(self.err("id", "expected a shot id, found an empty string"));
        }
        if self.id.contains(['/', '\\']) {
            return Err(self.err(
                "id",
                format!(
                    "expected a file-name-safe id (no '/' or '\\'), found {:?}",
                    self.id
                ),
            ));
        }
        if self.facility.trim().is_empty() {
            return Err(self.err(
                "facility",
                "expected a facility name or a .toml path, found an empty string",
            ));
        }
        let positive = |field: &str, v: f64| -> Result<(), SynthError> {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(self.err(field, format!("expected a finite number > 0, found {v}")))
            }
        };
        let finite = |field: &str, v: f64| -> Result<(), SynthError> {
            if v.is_finite() {
                Ok(())
            } else {
                Err(self.err(field, format!("expected a finite number, found {v}")))
            }
        };
        let m = &self.model;
        positive("model.mass_kg", m.mass_kg)?;
        positive("model.diameter_m", m.diameter_m)?;
        positive("model.ixx_kg_m2", m.ixx_kg_m2)?;
        positive("model.iyy_kg_m2", m.iyy_kg_m2)?;
        if let Some(v) = m.izz_kg_m2 {
            positive("model.izz_kg_m2", v)?;
        }
        if let Some(v) = m.xcg_m {
            positive("model.xcg_m", v)?;
        }
        positive("atmosphere.pressure_pa", self.atmosphere.pressure_pa)?;
        positive("atmosphere.temperature_k", self.atmosphere.temperature_k)?;
        if let Some(rh) = self.atmosphere.relative_humidity {
            if !(0.0..=1.0).contains(&rh) {
                return Err(self.err(
                    "atmosphere.relative_humidity",
                    format!("expected a fraction in [0, 1], found {rh}"),
                ));
            }
        }
        finite("mach_ref", self.mach_ref)?;
        aero_from_file(&self.aero, self.mach_ref).map_err(|e| self.err("aero", e))?;
        crate::physics::table::tables_from_file(&self.tables).map_err(|e| self.err("tables", e))?;
        self.validate_scatter()?;
        if let Some(s) = &self.sigma {
            if let Some(v) = s.position_m {
                positive("sigma.position_m", v)?;
            }
            if let Some(v) = s.angle_deg {
                positive("sigma.angle_deg", v)?;
            }
        }
        let i = &self.initial;
        for (field, v) in [
            ("initial.t_s", i.t_s),
            ("initial.x_m", i.x_m),
            ("initial.y_m", i.y_m),
            ("initial.z_m", i.z_m),
            ("initial.vy_m_s", i.vy_m_s),
            ("initial.vz_m_s", i.vz_m_s),
            ("initial.pitch_deg", i.pitch_deg),
            ("initial.yaw_deg", i.yaw_deg),
            ("initial.roll_deg", i.roll_deg),
            ("initial.p_rad_s", i.p_rad_s),
            ("initial.q_rad_s", i.q_rad_s),
            ("initial.r_rad_s", i.r_rad_s),
        ] {
            finite(field, v)?;
        }
        positive("initial.vx_m_s", i.vx_m_s)?;
        if !(self.t_max_s.is_finite() && self.t_max_s > i.t_s) {
            return Err(self.err(
                "t_max_s",
                format!(
                    "expected a time limit after initial.t_s = {} s, found {}",
                    i.t_s, self.t_max_s
                ),
            ));
        }
        if let Some(f) = self.missing_fraction {
            if !(0.0..=1.0).contains(&f) {
                return Err(self.err(
                    "missing_fraction",
                    format!("expected a probability in [0, 1], found {f}"),
                ));
            }
        }
        for (n, o) in self.outlier.iter().enumerate() {
            finite(&format!("outlier[{}].offset", n + 1), o.offset)?;
        }
        Ok(())
    }

    /// The channel of a `[[missing]]`/`[[outlier]]` entry, checked against `measure_roll`.
    pub(crate) fn channel(&self, field: &str, name: &str) -> Result<Channel, SynthError> {
        let c = Channel::ALL
            .into_iter()
            .find(|c| c.column() == name.trim())
            .ok_or_else(|| {
                self.err(
                    field,
                    format!(
                        "unknown channel {name:?}; expected one of {}",
                        Channel::ALL.map(Channel::column).join(", ")
                    ),
                )
            })?;
        if c == Channel::Roll && !self.measure_roll {
            return Err(self.err(
                field,
                "channel 'roll_deg' is not measured (measure_roll = false)",
            ));
        }
        Ok(c)
    }

    /// The measured channels, in table order.
    pub fn channels(&self) -> Vec<Channel> {
        Channel::ALL
            .into_iter()
            .filter(|&c| c != Channel::Roll || self.measure_roll)
            .collect()
    }
}

/// Find and load the spec's facility, as a shot file's facility is found (conventions.md §6):
/// a name is looked up from the spec's folder, a `.toml` path is relative to it.
pub fn resolve_facility(spec: &SimulationSpec) -> Result<Facility, SynthError> {
    let location =
        find_facility(&spec.facility, &spec.dir()).map_err(|e| e.named_by(spec.display_path()))?;
    if let FacilityLocation::File(path) = &location {
        if !path.is_file() {
            return Err(spec.err(
                "facility",
                format!(
                    "expected an existing facility file, found no file at '{}' (relative to the spec file)",
                    path.display()
                ),
            ));
        }
    }
    Ok(load_facility_at(&location)?)
}
