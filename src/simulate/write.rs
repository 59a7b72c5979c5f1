//! Writing a synthetic shot: the shot file, the measurement table and the truth file (and the
//! facility file beside them when the spec names one by path), each atomically
//! ([`crate::output::write_atomic`]).

use super::error::SynthError;
use super::spec::{AtmosphereSpec, ModelSpec, SigmaSpec, SimulationSpec};
use super::synth::{SyntheticShot, TruthFile};
use crate::input::facility::{find_facility, is_facility_path, FacilityLocation};
use crate::input::Facility;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// The files [`write_shot`] wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct Written {
    /// The shot file, `<out>/<id>.toml`.
    pub shot: PathBuf,
    /// The measurement table, `<out>/<id>.csv`.
    pub table: PathBuf,
    /// The truth file, `<out>/<id>.truth.json`.
    pub truth: PathBuf,
    /// The shot file's `facility` value (a name, or a file name beside the shot).
    pub facility_reference: String,
    /// The facility file copied beside the shot, if one was.
    pub facility_copy: Option<PathBuf>,
}

/// The shot file as written (conventions.md §6).
#[derive(Serialize)]
struct ShotOut<'a> {
    id: &'a str,
    facility: &'a str,
    measurements: String,
    model: &'a ModelSpec,
    atmosphere: &'a AtmosphereSpec,
    sigma: SigmaOut,
}

#[derive(Serialize)]
struct SigmaOut {
    position_m: f64,
    angle_deg: f64,
}

/// Write `bytes` to `path` atomically ([`crate::output::write_atomic`]).
fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), SynthError> {
    crate::output::write_atomic(path, bytes).map_err(|source| SynthError::Write {
        path: path.to_path_buf(),
        source,
    })
}

/// Decide the written shot's `facility` value, copying the facility file beside it if needed.
///
/// A facility given by name is written by name when that name, looked up from `out_dir`, finds the
/// same file. Otherwise (a path, or a name found only from the spec's folder) the facility file is
/// copied into `out_dir` under its own file name and referenced by that file name, so the shot
/// folder stays valid when moved. An existing file of that name is kept if it has the same bytes;
/// a different one is an error ([`SynthError::FacilityConflict`]), never overwritten.
fn facility_reference(
    spec: &SimulationSpec,
    facility: &Facility,
    out_dir: &Path,
) -> Result<(String, Option<PathBuf>), SynthError> {
    let value = spec.facility.trim();
    if !is_facility_path(value) {
        if let Ok(found) = find_facility(value, out_dir) {
            if found.same_as(&facility.location) {
                return Ok((value.to_string(), None));
            }
        }
    }
    let file_name = match &facility.location {
        FacilityLocation::File(p) => p.file_name().map(|n| n.to_string_lossy().into_owned()),
        FacilityLocation::Bundled(b) => Some(format!("{}.toml", b.name)),
    }
    .unwrap_or_else(|| format!("{}.toml", facility.name));
    let dest = out_dir.join(&file_name);
    let dest_location = FacilityLocation::File(dest.clone());
    if dest.exists() {
        if dest_location.same_as(&facility.location) {
            return Ok((file_name, None));
        }
        if dest_location.bytes()? == facility.location.bytes()? {
            return Ok((file_name, None));
        }
        return Err(SynthError::FacilityConflict {
            path: dest,
            facility: facility.path(),
        });
    }
    write_atomic(&dest, &facility.location.bytes()?)?;
    Ok((file_name, Some(dest)))
}

fn cell(v: Option<f64>, decimals: usize) -> String {
    v.map_or(String::new(), |v| format!("{v:.decimals$}"))
}

/// The measurement table text: header `station,t_s,x_m,y_m,z_m,pitch_deg,yaw_deg[,roll_deg]`, times
/// to 1e-10 s, positions to 1e-7 m, angles to 1e-6 deg, empty cells for missing values.
pub fn table_text(shot: &SyntheticShot) -> String {
    let mut s = String::from("station,t_s,x_m,y_m,z_m,pitch_deg,yaw_deg");
    if shot.measure_roll {
        s.push_str(",roll_deg");
    }
    s.push('\n');
    for r in &shot.rows {
        s.push_str(&format!(
            "{},{:.10},{},{},{},{},{}",
            r.station,
            r.t_s,
            cell(r.x_m, 7),
            cell(r.y_m, 7),
            cell(r.z_m, 7),
            cell(r.pitch_deg, 6),
            cell(r.yaw_deg, 6)
        ));
        if shot.measure_roll {
            s.push(',');
            s.push_str(&cell(r.roll_deg, 6));
        }
        s.push('\n');
    }
    s
}

/// Write `<id>.toml`, `<id>.csv` and `<id>.truth.json` into `out_dir` (created if missing), each
/// atomically (`<name>.tmp`, then rename).
///
/// `spec` and `facility` are those `shot` was simulated from. The shot file's `facility` is the
/// facility's name when that resolves from `out_dir` to the same file, else the file name of a copy
/// placed beside the shot (see [`Written::facility_copy`]). Its `[sigma]` is the σ of the noise. The
/// truth file's `case` is `spec` with that facility value and the σ used filled in, and the shot's
/// true terms as its `aero` (drawn, with a `[scatter]`; the population is then the truth file's
/// `population`).
pub fn write_shot(
    shot: &SyntheticShot,
    spec: &SimulationSpec,
    facility: &Facility,
    out_dir: &Path,
) -> Result<Written, SynthError> {
    std::fs::create_dir_all(out_dir).map_err(|source| SynthError::Write {
        path: out_dir.to_path_buf(),
        source,
    })?;
    let (facility_value, facility_copy) = facility_reference(spec, facility, out_dir)?;
    let shot_path = out_dir.join(format!("{}.toml", shot.id));
    let table_name = format!("{}.csv", shot.id);
    let table_path = out_dir.join(&table_name);
    let truth_path = out_dir.join(format!("{}.truth.json", shot.id));

    let sigma = SigmaOut {
        position_m: shot.sigma.position_m,
        angle_deg: shot.sigma.angle_rad.to_degrees(),
    };
    let out = ShotOut {
        id: &shot.id,
        facility: &facility_value,
        measurements: table_name,
        model: &spec.model,
        atmosphere: &spec.atmosphere,
        sigma,
    };
    let body = toml::to_string(&out).expect("a shot file always serialises to TOML");
    let spec_name = spec
        .path
        .file_name()
        .map_or("(in memory)".into(), |n| n.to_string_lossy());
    let header = format!(
        "# Synthetic shot written by `rangefit simulate` from spec {spec_name} (seed {}).\n\
         # The true trajectory and coefficients are in {}.truth.json.\n",
        spec.seed, shot.id
    );
    write_atomic(&shot_path, format!("{header}{body}").as_bytes())?;
    write_atomic(&table_path, table_text(shot).as_bytes())?;

    let mut case = spec.clone();
    case.facility = facility_value.clone();
    // The shot's own terms (drawn, with [scatter]), so that `case` reproduces this shot.
    case.aero = shot.aero.clone();
    case.scatter = None;
    case.sigma = Some(SigmaSpec {
        position_m: Some(out.sigma.position_m),
        angle_deg: Some(out.sigma.angle_deg),
    });
    let truth = TruthFile {
        case,
        rows: shot.truth.clone(),
        rho: shot.rho_kg_m3,
        speed_of_sound: shot.speed_of_sound_m_s,
        population: shot.population.clone(),
        trim: super::synth::truth_trims(spec, shot),
    };
    let mut json = serde_json::to_string_pretty(&truth).expect("a truth file always serialises");
    json.push('\n');
    write_atomic(&truth_path, json.as_bytes())?;

    Ok(Written {
        shot: shot_path,
        table: table_path,
        truth: truth_path,
        facility_reference: facility_value,
        facility_copy,
    })
}
