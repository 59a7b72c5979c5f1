//! Shot files (`<id>.toml`, conventions.md §6): the model, the air, the facility and the table.

use super::facility::{find_facility, is_facility_path, load_facility_at, FacilityLocation};
use super::files::{
    optional_finite, optional_positive, parse_toml, required, required_positive, required_text,
    AtmosphereFile, ModelFile, ShotFile,
};
use super::table::read_table;
use super::{error::read_text, InputError, Shot, Sigma};
use crate::physics::{Atmosphere, BodyProperties, Gas};
use std::path::Path;

/// Read and check a shot file, its facility and its measurement table.
///
/// Paths inside the shot file are relative to its folder. The facility is found by
/// [`find_facility`]; the σ of each channel is the table row's, else the shot's `[sigma]`, else the
/// facility's. Non-fatal findings (a station the facility lacks, a facility whose `name` differs from
/// what was asked, humidity given for a gas that is not air) go to [`Shot::warnings`].
pub fn load_shot(path: &Path) -> Result<Shot, InputError> {
    let text = read_text(path)?;
    let file: ShotFile = parse_toml(path, &text)?;
    let shot_dir = path.parent().unwrap_or_else(|| Path::new(""));
    let mut warnings = Vec::new();

    let id = required_text(path, "id", file.id.as_deref(), "the shot id")?;
    let facility_value = required_text(
        path,
        "facility",
        file.facility.as_deref(),
        "a facility name or a .toml path",
    )?;
    let measurements = required_text(
        path,
        "measurements",
        file.measurements.as_deref(),
        "the path of the measurement table",
    )?;
    let model = required(path, "model", file.model, "a [model] table")?;
    let body = body_from_file(path, &model)?;
    let atmosphere_file = required(path, "atmosphere", file.atmosphere, "an [atmosphere] table")?;
    let sigma_file = file.sigma.unwrap_or_default();
    let sigma_pos = optional_positive(path, "sigma.position_m", sigma_file.position_m)?;
    let sigma_ang = optional_positive(path, "sigma.angle_deg", sigma_file.angle_deg)?;

    // The facility.
    let location =
        find_facility(&facility_value, shot_dir).map_err(|e| e.named_by(path.to_path_buf()))?;
    let facility_path = location.display_path();
    if matches!(&location, FacilityLocation::File(p) if is_facility_path(&facility_value) && !p.is_file())
    {
        return Err(InputError::field(
            path,
            "facility",
            format!(
                "expected an existing facility file, found no file at '{}' (from \"{facility_value}\", relative to the shot file)",
                facility_path.display()
            ),
        ));
    }
    let facility = load_facility_at(&location)?;
    if is_facility_path(&facility_value) {
        let stem = facility_path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned());
        if stem.as_deref() != Some(facility.name.as_str()) {
            warnings.push(format!(
                "{}: facility name '{}' differs from file name '{}'",
                facility_path.display(),
                facility.name,
                facility_path
                    .file_name()
                    .map(|s| s.to_string_lossy())
                    .unwrap_or_default()
            ));
        }
    } else if facility.name != facility_value {
        warnings.push(format!(
            "{}: field 'facility': asked for facility '{facility_value}', but {} declares name = '{}' \
             (facility name differs from file name)",
            path.display(),
            facility_path.display(),
            facility.name
        ));
    }

    let atmosphere = atmosphere_from_file(path, &atmosphere_file, facility.gas, &mut warnings)?;

    // The table.
    let table_path = shot_dir.join(&measurements);
    if !table_path.is_file() {
        return Err(InputError::field(
            path,
            "measurements",
            format!(
                "expected an existing measurement table, found no file at '{}'",
                table_path.display()
            ),
        ));
    }
    let default_sigma = Sigma {
        position_m: sigma_pos.unwrap_or(facility.sigma.position_m),
        angle_rad: sigma_ang.map_or(facility.sigma.angle_rad, f64::to_radians),
    };
    let table = read_table(&table_path, &facility, default_sigma)?;
    warnings.extend(table.warnings);

    Ok(Shot {
        id,
        path: path.to_path_buf(),
        table_path,
        facility,
        body,
        atmosphere,
        observations: table.observations,
        warnings,
    })
}

fn body_from_file(path: &Path, m: &ModelFile) -> Result<BodyProperties, InputError> {
    let iyy_kg_m2 = required_positive(path, "model.iyy_kg_m2", m.iyy_kg_m2)?;
    Ok(BodyProperties {
        mass_kg: required_positive(path, "model.mass_kg", m.mass_kg)?,
        diameter_m: required_positive(path, "model.diameter_m", m.diameter_m)?,
        ixx_kg_m2: required_positive(path, "model.ixx_kg_m2", m.ixx_kg_m2)?,
        iyy_kg_m2,
        izz_kg_m2: optional_positive(path, "model.izz_kg_m2", m.izz_kg_m2)?.unwrap_or(iyy_kg_m2),
        products_kg_m2: [
            optional_finite(path, "model.ixy_kg_m2", m.ixy_kg_m2)?.unwrap_or(0.0),
            optional_finite(path, "model.ixz_kg_m2", m.ixz_kg_m2)?.unwrap_or(0.0),
            optional_finite(path, "model.iyz_kg_m2", m.iyz_kg_m2)?.unwrap_or(0.0),
        ],
        xcg_m: optional_positive(path, "model.xcg_m", m.xcg_m)?,
    })
}

fn atmosphere_from_file(
    path: &Path,
    a: &AtmosphereFile,
    gas: Gas,
    warnings: &mut Vec<String>,
) -> Result<Atmosphere, InputError> {
    let pressure_pa = required_positive(path, "atmosphere.pressure_pa", a.pressure_pa)?;
    let temperature_k = required_positive(path, "atmosphere.temperature_k", a.temperature_k)?;
    let mut relative_humidity = match a.relative_humidity {
        Some(rh) if !(0.0..=1.0).contains(&rh) => {
            return Err(InputError::field(
                path,
                "atmosphere.relative_humidity",
                format!("expected a fraction in [0, 1], found {rh}"),
            ))
        }
        rh => rh,
    };
    if relative_humidity.is_some() && gas != Gas::DRY_AIR {
        warnings.push(format!(
            "{}: field 'atmosphere.relative_humidity': the facility's test gas is not air; humidity ignored",
            path.display()
        ));
        relative_humidity = None;
    }
    Ok(Atmosphere {
        pressure_pa,
        temperature_k,
        relative_humidity,
        gas,
    })
}
