//! Synthetic shots: simulate a flight through a facility's stations, add seeded measurement noise,
//! and write the shot files a user would have (`<id>.toml`, `<id>.csv`) plus the truth
//! (`<id>.truth.json`).
//!
//! A [`SimulationSpec`] (TOML, `rangefit simulate SPEC.toml`) has the shape of the reference shots'
//! `case` object (`tests/data/reference/*.truth.json`); the truth file of a simulated shot is the
//! spec as JSON plus the noise-free rows, so its `case` can be read back as a spec.
//!
//! The measurement model is conventions.md §5: station `i` measures the state at its crossing time
//! `t_i` (the time the CG crosses the station's `x_m`, taken as exact), and each measured channel is
//! the noise-free value plus an independent Gaussian error `N(0, σ²)` — `σ_pos` for X, Y, Z (X too:
//! the station survey and film reading scatter downrange as well), `σ_ang` for θ, ψ (and φ when
//! `measure_roll`). Noisy angles are wrapped into `(−180°, 180°]`.
//!
//! Determinism: the noise comes from `ChaCha8Rng::seed_from_u64(seed)` (stream 0), six normal draws
//! per station in table order `x, y, z, pitch, yaw, roll` (the roll draw is made even when roll is not
//! measured, so `measure_roll` does not shift the other channels' noise). Random dropping of cells
//! (`missing_fraction`) uses the same seed on stream 1, so it does not shift the noise either.

use crate::input::error::read_text;
use crate::input::facility::{find_facility, is_facility_path, load_facility};
use crate::input::{Channel, Facility, InputError, Sigma};
use crate::physics::eom::flow_angles;
use crate::physics::frames::euler_from_quat;
use crate::physics::{Atmosphere, BodyProperties, FlightContext, Gas};
use crate::simulate::integrator::{crossings, IntegratorSettings, SimError};
use crate::simulate::spec::{aero_from_file, AeroTermsFile, InitialStateFile};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};
use std::collections::HashSet;
use std::path::{Path, PathBuf};

/// Default of `t_max_s`, s.
pub const DEFAULT_T_MAX_S: f64 = 5.0;

/// Placeholder shown in messages for a spec built in code (no file).
const IN_MEMORY_SPEC: &str = "<simulation spec>";

fn default_t_max_s() -> f64 {
    DEFAULT_T_MAX_S
}

fn is_false(b: &bool) -> bool {
    !*b
}

fn is_zero(s: &u64) -> bool {
    *s == 0
}

/// A simulation spec file (`rangefit simulate SPEC.toml`); also the `case` of a truth file.
///
/// Paths inside it (a `facility` ending in `.toml`) are relative to the spec file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimulationSpec {
    /// Shot identifier; the files written are `<id>.toml`, `<id>.csv`, `<id>.truth.json`.
    pub id: String,
    /// Facility name, or a path ending in `.toml` relative to the spec file (found as a shot
    /// file's facility is, conventions.md §6).
    pub facility: String,
    /// Noise seed (default 0).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub seed: u64,
    /// Mass properties of the model.
    pub model: ModelSpec,
    /// Still air of the test (the gas is the facility's).
    pub atmosphere: AtmosphereSpec,
    /// Reference Mach number `M_ref` of the aerodynamic terms.
    pub mach_ref: f64,
    /// True aerodynamic coefficients, `{"Cm": [[value, alpha_power, mach_power], …], …}`.
    pub aero: AeroTermsFile,
    /// Measurement precision of the noise; each field defaults to the facility's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sigma: Option<SigmaSpec>,
    /// Initial state, upstream of the first station.
    pub initial: InitialStateFile,
    /// Time limit of the simulation, s (default 5); every station must be reached before it.
    #[serde(default = "default_t_max_s")]
    pub t_max_s: f64,
    /// Whether stations measure roll φ (default false: the roll column is not written).
    #[serde(default, skip_serializing_if = "is_false")]
    pub measure_roll: bool,
    /// Ids of the facility's stations to use (default all), taken in downrange order.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stations: Option<Vec<String>>,
    /// Cells to leave empty ("not measured").
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub missing: Vec<CellSpec>,
    /// Probability 0..1 with which each other measured cell is dropped (seeded; default none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub missing_fraction: Option<f64>,
    /// Gross errors added to single cells after the noise.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub outlier: Vec<OutlierSpec>,
    /// The file the spec was read from (empty for a spec built in code); not part of the file.
    #[serde(skip)]
    pub path: PathBuf,
}

/// The `[model]` table of a spec (as a shot file's, conventions.md §6).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelSpec {
    /// Mass, kg.
    pub mass_kg: f64,
    /// Reference diameter D, m.
    pub diameter_m: f64,
    /// Axial moment of inertia, kg m².
    pub ixx_kg_m2: f64,
    /// Transverse moment of inertia about y, kg m².
    pub iyy_kg_m2: f64,
    /// Transverse moment of inertia about z, kg m² (default `iyy_kg_m2`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub izz_kg_m2: Option<f64>,
    /// CG position aft of the nose, m (optional; for reports).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub xcg_m: Option<f64>,
}

/// The `[atmosphere]` table of a spec.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AtmosphereSpec {
    /// Static pressure, Pa.
    pub pressure_pa: f64,
    /// Static temperature, K.
    pub temperature_k: f64,
    /// Relative humidity 0..1 (air only; default dry).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub relative_humidity: Option<f64>,
}

/// The `[sigma]` table of a spec: 1-σ of the noise added, file units.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SigmaSpec {
    /// Position σ, m (default the facility's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub position_m: Option<f64>,
    /// Angle σ, deg (default the facility's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub angle_deg: Option<f64>,
}

/// One cell of the table: a station and a channel column.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CellSpec {
    /// Station id (one of the stations used).
    pub station: String,
    /// Channel column: `x_m`, `y_m`, `z_m`, `pitch_deg`, `yaw_deg` or `roll_deg`.
    pub channel: String,
}

/// A gross error: `offset` (in the channel's unit, m or deg) added to one noisy cell.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutlierSpec {
    /// Station id (one of the stations used).
    pub station: String,
    /// Channel column, as in [`CellSpec::channel`].
    pub channel: String,
    /// Offset added to the noisy value, m or deg.
    pub offset: f64,
}

/// Why a synthetic shot could not be made or written.
#[derive(Debug, thiserror::Error)]
pub enum SynthError {
    /// The spec or the facility is bad (names the file and field).
    #[error(transparent)]
    Input(#[from] InputError),
    /// The flight could not be simulated (diverging model, too many steps, …).
    #[error("{}: simulating shot '{id}': {source}", path.display())]
    Simulation {
        /// The spec file.
        path: PathBuf,
        /// The shot id.
        id: String,
        /// The integrator's error.
        source: SimError,
    },
    /// A file could not be written.
    #[error("{}: cannot write: {source}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// The operating-system error.
        source: std::io::Error,
    },
    /// The facility cannot be placed beside the shot without overwriting a different file.
    #[error("{}: exists and differs from the facility file {}; remove it or choose another output folder", path.display(), facility.display())]
    FacilityConflict {
        /// The file in the output folder.
        path: PathBuf,
        /// The facility file that was to be copied there.
        facility: PathBuf,
    },
}

/// One row of the written measurement table, file units; `None` = not measured (empty cell).
#[derive(Debug, Clone, PartialEq)]
pub struct MeasuredRow {
    /// Station id.
    pub station: String,
    /// Station time, s (the exact crossing time).
    pub t_s: f64,
    /// Measured X, m.
    pub x_m: Option<f64>,
    /// Measured Y, m.
    pub y_m: Option<f64>,
    /// Measured Z, m.
    pub z_m: Option<f64>,
    /// Measured pitch θ, deg.
    pub pitch_deg: Option<f64>,
    /// Measured yaw ψ, deg.
    pub yaw_deg: Option<f64>,
    /// Measured roll φ, deg (always `None` unless the spec's `measure_roll`).
    pub roll_deg: Option<f64>,
}

impl MeasuredRow {
    /// The measured value of a channel, file units.
    pub fn get(&self, c: Channel) -> Option<f64> {
        match c {
            Channel::X => self.x_m,
            Channel::Y => self.y_m,
            Channel::Z => self.z_m,
            Channel::Pitch => self.pitch_deg,
            Channel::Yaw => self.yaw_deg,
            Channel::Roll => self.roll_deg,
        }
    }

    fn slot(&mut self, c: Channel) -> &mut Option<f64> {
        match c {
            Channel::X => &mut self.x_m,
            Channel::Y => &mut self.y_m,
            Channel::Z => &mut self.z_m,
            Channel::Pitch => &mut self.pitch_deg,
            Channel::Yaw => &mut self.yaw_deg,
            Channel::Roll => &mut self.roll_deg,
        }
    }
}

/// A noise-free row of a truth file (the field names of the reference truth rows).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TruthRow {
    /// Station id.
    pub station: String,
    /// Crossing time, s.
    pub t_s: f64,
    /// Total angle of attack α_t, deg.
    pub alpha_t_deg: f64,
    /// Mach number.
    pub mach: f64,
    /// X of the CG, m (the station's `x_m` to within 1e-10 m).
    pub x_m: f64,
    /// Y of the CG, m.
    pub y_m: f64,
    /// Z of the CG, m.
    pub z_m: f64,
    /// Pitch θ, deg.
    pub pitch_deg: f64,
    /// Yaw ψ, deg.
    pub yaw_deg: f64,
    /// Roll φ, deg.
    pub roll_deg: f64,
}

impl TruthRow {
    /// The noise-free value of a channel, file units.
    pub fn get(&self, c: Channel) -> f64 {
        match c {
            Channel::X => self.x_m,
            Channel::Y => self.y_m,
            Channel::Z => self.z_m,
            Channel::Pitch => self.pitch_deg,
            Channel::Yaw => self.yaw_deg,
            Channel::Roll => self.roll_deg,
        }
    }
}

/// A truth file, `<id>.truth.json` (the shape of `tests/data/reference/*.truth.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TruthFile {
    /// The spec that made the shot, with the seed used, the σ used and the facility as referenced
    /// by the written shot file (readable back as a spec from the truth file's folder).
    pub case: SimulationSpec,
    /// Noise-free rows, one per station used.
    pub rows: Vec<TruthRow>,
    /// Air density, kg/m³.
    pub rho: f64,
    /// Speed of sound, m/s.
    pub speed_of_sound: f64,
}

/// A simulated shot: what was measured (noisy) and what was true.
#[derive(Debug, Clone, PartialEq)]
pub struct SyntheticShot {
    /// Shot id.
    pub id: String,
    /// Name of the facility it was simulated in.
    pub facility_name: String,
    /// The σ of the noise added, SI.
    pub sigma: Sigma,
    /// Whether roll is measured (and its column written).
    pub measure_roll: bool,
    /// Noisy rows, with missing cells and outliers applied, one per station used.
    pub rows: Vec<MeasuredRow>,
    /// Noise-free rows, one per station used.
    pub truth: Vec<TruthRow>,
    /// Air density, kg/m³.
    pub rho_kg_m3: f64,
    /// Speed of sound, m/s.
    pub speed_of_sound_m_s: f64,
}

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

impl SimulationSpec {
    /// The path shown in messages: the spec file, or a placeholder for a spec built in code.
    pub fn display_path(&self) -> PathBuf {
        if self.path.as_os_str().is_empty() {
            PathBuf::from(IN_MEMORY_SPEC)
        } else {
            self.path.clone()
        }
    }

    /// The folder paths in the spec are relative to (the spec's folder; `.` when built in code).
    pub fn dir(&self) -> PathBuf {
        match self.path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        }
    }

    fn err(&self, field: impl Into<String>, message: impl Into<String>) -> SynthError {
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
        if i.pitch_deg.abs() >= 90.0 {
            return Err(self.err(
                "initial.pitch_deg",
                format!("expected |pitch| < 90 deg, found {}", i.pitch_deg),
            ));
        }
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
    fn channel(&self, field: &str, name: &str) -> Result<Channel, SynthError> {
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

/// Read a spec file and check it ([`SimulationSpec::validate`]); errors name the file and field.
pub fn load_spec(path: &Path) -> Result<SimulationSpec, SynthError> {
    let text = read_text(path)?;
    let mut spec: SimulationSpec =
        toml::from_str(&text).map_err(|e| InputError::toml(path, &text, &e))?;
    spec.path = path.to_path_buf();
    spec.validate()?;
    Ok(spec)
}

/// Find and load the spec's facility, as a shot file's facility is found (conventions.md §6):
/// a name is looked up from the spec's folder, a `.toml` path is relative to it.
pub fn resolve_facility(spec: &SimulationSpec) -> Result<Facility, SynthError> {
    let path = find_facility(&spec.facility, &spec.dir()).map_err(|e| match e {
        InputError::FacilityNotFound {
            value, searched, ..
        } => InputError::FacilityNotFound {
            path: spec.display_path(),
            value,
            searched,
        },
        other => other,
    })?;
    if !path.is_file() {
        return Err(spec.err(
            "facility",
            format!(
                "expected an existing facility file, found no file at '{}' (relative to the spec file)",
                path.display()
            ),
        ));
    }
    Ok(load_facility(&path)?)
}

/// Wrap an angle in degrees into `(−180, 180]`.
fn wrap_deg(a: f64) -> f64 {
    let r = a.rem_euclid(360.0);
    if r > 180.0 {
        r - 360.0
    } else {
        r
    }
}

/// Simulate a shot: station crossings, noise-free values, seeded noise, missing cells, outliers.
///
/// Each station's time is the model's crossing time of the station's `x_m` ([`crossings`], default
/// [`IntegratorSettings`]). The air is the spec's pressure, temperature and humidity in the
/// facility's gas; gravity is the facility's. Checks that need the facility (stations known, every
/// station reached before `t_max_s`, missing/outlier cells on stations used) name the spec's field.
pub fn simulate_shot(
    spec: &SimulationSpec,
    facility: &Facility,
) -> Result<SyntheticShot, SynthError> {
    spec.validate()?;

    // Stations used, in downrange order.
    let stations: Vec<&crate::input::Station> = match &spec.stations {
        None => facility.stations.iter().collect(),
        Some(ids) => {
            if ids.is_empty() {
                return Err(spec.err(
                    "stations",
                    "expected at least one station id (omit the field to use all)",
                ));
            }
            let mut wanted = HashSet::new();
            for (n, id) in ids.iter().enumerate() {
                if facility.station(id).is_none() {
                    return Err(spec.err(
                        format!("stations[{}]", n + 1),
                        format!(
                            "station '{id}' is not a station of facility '{}' ({})",
                            facility.name,
                            facility.path.display()
                        ),
                    ));
                }
                if !wanted.insert(id.as_str()) {
                    return Err(spec.err(
                        format!("stations[{}]", n + 1),
                        format!("station '{id}' is listed twice"),
                    ));
                }
            }
            facility
                .stations
                .iter()
                .filter(|s| wanted.contains(s.id.as_str()))
                .collect()
        }
    };
    let first = stations[0];
    if spec.initial.x_m >= first.x_m {
        return Err(spec.err(
            "initial.x_m",
            format!(
                "expected the initial state upstream of the first station '{}' (x_m = {}), found x_m = {}",
                first.id, first.x_m, spec.initial.x_m
            ),
        ));
    }

    // Missing cells and outliers, checked against the stations used.
    let index_of = |field: &str, id: &str| -> Result<usize, SynthError> {
        stations
            .iter()
            .position(|s| s.id == id.trim())
            .ok_or_else(|| {
                spec.err(
                    field,
                    format!(
                        "station '{id}' is not among the stations used (facility '{}'{})",
                        facility.name,
                        if spec.stations.is_some() {
                            ", field 'stations'"
                        } else {
                            ""
                        }
                    ),
                )
            })
    };
    let mut missing: HashSet<(usize, Channel)> = HashSet::new();
    for (n, m) in spec.missing.iter().enumerate() {
        let i = index_of(&format!("missing[{}].station", n + 1), &m.station)?;
        let c = spec.channel(&format!("missing[{}].channel", n + 1), &m.channel)?;
        missing.insert((i, c));
    }
    let mut outliers: Vec<(usize, Channel, f64)> = Vec::new();
    for (n, o) in spec.outlier.iter().enumerate() {
        let i = index_of(&format!("outlier[{}].station", n + 1), &o.station)?;
        let c = spec.channel(&format!("outlier[{}].channel", n + 1), &o.channel)?;
        if missing.contains(&(i, c)) {
            return Err(spec.err(
                format!("outlier[{}]", n + 1),
                format!(
                    "cell ({}, {}) is also listed in [[missing]]; an outlier needs a measured cell",
                    o.station, o.channel
                ),
            ));
        }
        if outliers.iter().any(|&(j, d, _)| (j, d) == (i, c)) {
            return Err(spec.err(
                format!("outlier[{}]", n + 1),
                format!("cell ({}, {}) is listed twice", o.station, o.channel),
            ));
        }
        outliers.push((i, c, o.offset));
    }

    // The flight.
    let sigma = Sigma {
        position_m: spec
            .sigma
            .and_then(|s| s.position_m)
            .unwrap_or(facility.sigma.position_m),
        angle_rad: spec
            .sigma
            .and_then(|s| s.angle_deg)
            .map_or(facility.sigma.angle_rad, f64::to_radians),
    };
    if spec.atmosphere.relative_humidity.is_some() && facility.gas != Gas::DRY_AIR {
        return Err(spec.err(
            "atmosphere.relative_humidity",
            format!(
                "facility '{}' has a test gas other than air; humidity applies to air only",
                facility.name
            ),
        ));
    }
    let body = body_of(&spec.model);
    let atmosphere = Atmosphere {
        pressure_pa: spec.atmosphere.pressure_pa,
        temperature_k: spec.atmosphere.temperature_k,
        relative_humidity: spec.atmosphere.relative_humidity,
        gas: facility.gas,
    };
    let ctx = FlightContext::new(&body, &atmosphere, facility.gravity_m_s2);
    let aero = aero_from_file(&spec.aero, spec.mach_ref).map_err(|e| spec.err("aero", e))?;
    let xs: Vec<f64> = stations.iter().map(|s| s.x_m).collect();
    let states = crossings(
        &ctx,
        &aero,
        spec.initial.t_s,
        spec.initial.state_vector(),
        &xs,
        spec.t_max_s,
        IntegratorSettings::default(),
    )
    .map_err(|e| match e {
        SimError::StationNotReached { x_m, t_s } => {
            let id = stations
                .iter()
                .find(|s| s.x_m == x_m)
                .map_or("?", |s| s.id.as_str());
            spec.err(
                "t_max_s",
                format!(
                    "station '{id}' (x_m = {x_m}) not reached by t = {t_s} s; raise t_max_s \
                     (now {}) or check the initial velocity and the drag",
                    spec.t_max_s
                ),
            )
        }
        source => SynthError::Simulation {
            path: spec.display_path(),
            id: spec.id.clone(),
            source,
        },
    })?;

    let truth: Vec<TruthRow> = stations
        .iter()
        .zip(&states)
        .map(|(s, (t, y))| {
            let (roll, pitch, yaw) = euler_from_quat(&[y[6], y[7], y[8], y[9]]);
            let flow = flow_angles(y, &ctx);
            TruthRow {
                station: s.id.clone(),
                t_s: *t,
                alpha_t_deg: flow.alpha_t_rad.to_degrees(),
                mach: flow.mach,
                x_m: y[0],
                y_m: y[1],
                z_m: y[2],
                pitch_deg: pitch.to_degrees(),
                yaw_deg: yaw.to_degrees(),
                roll_deg: roll.to_degrees(),
            }
        })
        .collect();

    // Noise: six draws per station in table order, always (see the module page).
    let pos_noise = Normal::new(0.0, sigma.position_m).expect("σ > 0 checked");
    let ang_noise = Normal::new(0.0, sigma.angle_rad.to_degrees()).expect("σ > 0 checked");
    let mut noise_rng = ChaCha8Rng::seed_from_u64(spec.seed);
    let mut drop_rng = ChaCha8Rng::seed_from_u64(spec.seed);
    drop_rng.set_stream(1);
    let channels = spec.channels();
    let mut rows = Vec::with_capacity(truth.len());
    for (i, tr) in truth.iter().enumerate() {
        let mut row = MeasuredRow {
            station: tr.station.clone(),
            t_s: tr.t_s,
            x_m: None,
            y_m: None,
            z_m: None,
            pitch_deg: None,
            yaw_deg: None,
            roll_deg: None,
        };
        for c in Channel::ALL {
            let v = if c.is_angle() {
                wrap_deg(tr.get(c) + ang_noise.sample(&mut noise_rng))
            } else {
                tr.get(c) + pos_noise.sample(&mut noise_rng)
            };
            if channels.contains(&c) {
                *row.slot(c) = Some(v);
            }
        }
        for &c in &channels {
            let explicit_outlier = outliers.iter().any(|&(j, d, _)| (j, d) == (i, c));
            let dropped = match spec.missing_fraction {
                // One draw per measured cell, whether or not it is exempt, to keep the stream aligned.
                Some(f) => drop_rng.gen::<f64>() < f && !explicit_outlier,
                None => false,
            };
            if dropped || missing.contains(&(i, c)) {
                *row.slot(c) = None;
            }
        }
        rows.push(row);
    }
    for &(i, c, offset) in &outliers {
        let slot = rows[i].slot(c);
        if let Some(v) = slot {
            *v = if c.is_angle() {
                wrap_deg(*v + offset)
            } else {
                *v + offset
            };
        }
    }

    Ok(SyntheticShot {
        id: spec.id.clone(),
        facility_name: facility.name.clone(),
        sigma,
        measure_roll: spec.measure_roll,
        rows,
        truth,
        rho_kg_m3: ctx.density_kg_m3,
        speed_of_sound_m_s: ctx.speed_of_sound_m_s,
    })
}

fn body_of(m: &ModelSpec) -> BodyProperties {
    BodyProperties {
        mass_kg: m.mass_kg,
        diameter_m: m.diameter_m,
        ixx_kg_m2: m.ixx_kg_m2,
        iyy_kg_m2: m.iyy_kg_m2,
        izz_kg_m2: m.izz_kg_m2.unwrap_or(m.iyy_kg_m2),
        products_kg_m2: [0.0; 3],
        xcg_m: m.xcg_m,
    }
}

// ---------------------------------------------------------------------------------------------
// Writing.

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

/// Write `bytes` to `path` atomically: to `<name>.tmp` in the same folder, then rename.
fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), SynthError> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    std::fs::write(&tmp, bytes).map_err(|source| SynthError::Write {
        path: tmp.clone(),
        source,
    })?;
    std::fs::rename(&tmp, path).map_err(|source| SynthError::Write {
        path: path.to_path_buf(),
        source,
    })
}

fn same_file(a: &Path, b: &Path) -> bool {
    matches!((a.canonicalize(), b.canonicalize()), (Ok(x), Ok(y)) if x == y)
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
            if same_file(&found, &facility.path) {
                return Ok((value.to_string(), None));
            }
        }
    }
    let file_name = facility
        .path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| format!("{}.toml", facility.name));
    let dest = out_dir.join(&file_name);
    if dest.exists() {
        if same_file(&dest, &facility.path) {
            return Ok((file_name, None));
        }
        let read = |p: &Path| {
            std::fs::read(p).map_err(|source| {
                SynthError::Input(InputError::Io {
                    path: p.to_path_buf(),
                    source,
                })
            })
        };
        if read(&dest)? == read(&facility.path)? {
            return Ok((file_name, None));
        }
        return Err(SynthError::FacilityConflict {
            path: dest,
            facility: facility.path.clone(),
        });
    }
    let bytes = std::fs::read(&facility.path).map_err(|source| {
        SynthError::Input(InputError::Io {
            path: facility.path.clone(),
            source,
        })
    })?;
    write_atomic(&dest, &bytes)?;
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
/// truth file's `case` is `spec` with that facility value and the σ used filled in.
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
    case.sigma = Some(SigmaSpec {
        position_m: Some(out.sigma.position_m),
        angle_deg: Some(out.sigma.angle_deg),
    });
    let truth = TruthFile {
        case,
        rows: shot.truth.clone(),
        rho: shot.rho_kg_m3,
        speed_of_sound: shot.speed_of_sound_m_s,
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_deg_range() {
        assert_eq!(wrap_deg(180.0), 180.0);
        assert_eq!(wrap_deg(-180.0), 180.0);
        assert!((wrap_deg(181.0) + 179.0).abs() < 1e-12);
        assert!((wrap_deg(-181.0) - 179.0).abs() < 1e-12);
        assert_eq!(wrap_deg(3.5), 3.5);
    }
}
