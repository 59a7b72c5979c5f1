//! Plain serde structs that mirror the TOML files of conventions.md §6 field for field, with units in
//! their names. Nothing here is checked; [`crate::input::facility`] and [`crate::input::shot`] convert
//! them into the domain types and check every invariant.
//!
//! Fields that the format requires are still `Option` here, so that a missing one is reported as
//! `field 'model.ixx_kg_m2': required, missing` rather than as a bare parser message. Unknown fields
//! are rejected (`deny_unknown_fields`), so a misspelt field is named with its line and column.

use serde::Deserialize;

/// A facility file, `ranges/<name>.toml`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FacilityFile {
    /// Identifier used by shot files (required).
    pub name: Option<String>,
    /// Free text (optional, default "").
    pub description: Option<String>,
    /// Gravitational acceleration, m/s² (optional, default 9.80665).
    pub gravity_m_s2: Option<f64>,
    /// Default measurement precision (required).
    pub sigma: Option<SigmaFile>,
    /// Test gas (optional, default dry air).
    pub gas: Option<GasFile>,
    /// Stations, downrange order (at least one).
    #[serde(default)]
    pub station: Vec<StationFile>,
}

/// A `[sigma]` table: 1-σ precisions in file units.
#[derive(Debug, Clone, Copy, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SigmaFile {
    /// Position precision, m.
    pub position_m: Option<f64>,
    /// Angle precision, deg.
    pub angle_deg: Option<f64>,
}

/// A `[gas]` table of a facility: a test gas other than dry air (all fields required).
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GasFile {
    /// Specific gas constant, J/(kg K).
    pub r_gas_j_kg_k: Option<f64>,
    /// Ratio of specific heats (> 1).
    pub gamma: Option<f64>,
    /// Sutherland constant C₁, kg/(m s K^0.5).
    pub sutherland_c1: Option<f64>,
    /// Sutherland temperature S, K.
    pub sutherland_s_k: Option<f64>,
}

/// A `[[station]]` entry.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StationFile {
    /// Station identifier.
    pub id: Option<String>,
    /// Downrange position, m.
    pub x_m: Option<f64>,
}

/// A shot file, `<id>.toml`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShotFile {
    /// Shot identifier.
    pub id: Option<String>,
    /// Facility name, or a path (ending in `.toml`) relative to the shot file.
    pub facility: Option<String>,
    /// Measurement table, path relative to the shot file.
    pub measurements: Option<String>,
    /// Mass properties of the model.
    pub model: Option<ModelFile>,
    /// Still air of the test.
    pub atmosphere: Option<AtmosphereFile>,
    /// Optional precision overriding the facility's.
    pub sigma: Option<SigmaFile>,
}

/// The `[model]` table of a shot.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelFile {
    /// Mass, kg (required).
    pub mass_kg: Option<f64>,
    /// Reference diameter, m (required).
    pub diameter_m: Option<f64>,
    /// Axial moment of inertia, kg m² (required).
    pub ixx_kg_m2: Option<f64>,
    /// Transverse moment of inertia about y, kg m² (required).
    pub iyy_kg_m2: Option<f64>,
    /// Transverse moment of inertia about z, kg m² (default `iyy_kg_m2`).
    pub izz_kg_m2: Option<f64>,
    /// Product of inertia Ixy, kg m² (default 0).
    pub ixy_kg_m2: Option<f64>,
    /// Product of inertia Ixz, kg m² (default 0).
    pub ixz_kg_m2: Option<f64>,
    /// Product of inertia Iyz, kg m² (default 0).
    pub iyz_kg_m2: Option<f64>,
    /// CG position aft of the nose, m (optional).
    pub xcg_m: Option<f64>,
}

/// The `[atmosphere]` table of a shot.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AtmosphereFile {
    /// Static pressure, Pa (required).
    pub pressure_pa: Option<f64>,
    /// Static temperature, K (required).
    pub temperature_k: Option<f64>,
    /// Relative humidity 0..1 (optional; air only).
    pub relative_humidity: Option<f64>,
}

// ---------------------------------------------------------------------------------------------
// Checks shared by the facility and shot loaders. Each names the file and the dotted field.

use super::InputError;
use std::path::Path;

/// A required value: present, else `field '…': required, missing (expected …)`.
pub(crate) fn required<T>(
    path: &Path,
    field: &str,
    value: Option<T>,
    expected: &str,
) -> Result<T, InputError> {
    value.ok_or_else(|| {
        InputError::field(
            path,
            field,
            format!("required, missing (expected {expected})"),
        )
    })
}

/// A finite number > 0.
pub(crate) fn positive(path: &Path, field: &str, value: f64) -> Result<f64, InputError> {
    if !value.is_finite() {
        Err(InputError::field(
            path,
            field,
            format!("expected a finite number > 0, found {value}"),
        ))
    } else if value <= 0.0 {
        Err(InputError::field(
            path,
            field,
            format!("expected a number > 0, found {value}"),
        ))
    } else {
        Ok(value)
    }
}

/// A required finite number > 0.
pub(crate) fn required_positive(
    path: &Path,
    field: &str,
    value: Option<f64>,
) -> Result<f64, InputError> {
    positive(path, field, required(path, field, value, "a number > 0")?)
}

/// An optional finite number > 0.
pub(crate) fn optional_positive(
    path: &Path,
    field: &str,
    value: Option<f64>,
) -> Result<Option<f64>, InputError> {
    value.map(|v| positive(path, field, v)).transpose()
}

/// An optional finite number (any sign).
pub(crate) fn optional_finite(
    path: &Path,
    field: &str,
    value: Option<f64>,
) -> Result<Option<f64>, InputError> {
    match value {
        Some(v) if !v.is_finite() => Err(InputError::field(
            path,
            field,
            format!("expected a finite number, found {v}"),
        )),
        v => Ok(v),
    }
}

/// A required, non-blank string (trimmed).
pub(crate) fn required_text(
    path: &Path,
    field: &str,
    value: Option<&str>,
    expected: &str,
) -> Result<String, InputError> {
    let v = required(path, field, value, expected)?.trim();
    if v.is_empty() {
        Err(InputError::field(
            path,
            field,
            format!("expected {expected}, found an empty string"),
        ))
    } else {
        Ok(v.to_string())
    }
}

/// Parse a TOML file's text, locating any error by line and column.
pub(crate) fn parse_toml<T: serde::de::DeserializeOwned>(
    path: &Path,
    text: &str,
) -> Result<T, InputError> {
    toml::from_str(text).map_err(|e| InputError::toml(path, text, &e))
}
