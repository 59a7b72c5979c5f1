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
//! The draws of a `[scatter]` table (the shot's own true aerodynamics, [`super::scatter`]) use
//! streams of their own, so `[scatter]` does not shift the noise: the same spec with and without
//! it gives the same measured − true differences.
//!
//! The spec format is [`super::spec`], its checks [`super::validate`], the writing of the files
//! [`super::write`]; their items are re-exported here.

pub use super::error::SynthError;
pub use super::scatter::{Population, ScatterDraw};
pub use super::spec::{
    load_spec, AeroTermsFile, AtmosphereSpec, CellSpec, ModelSpec, OutlierSpec, ScatterSpec,
    ScatterTermSpec, SigmaSpec, SimulationSpec, DEFAULT_T_MAX_S,
};
pub use super::validate::resolve_facility;

use crate::input::{Channel, Facility, Sigma};
use crate::physics::eom::flow_angles;
use crate::physics::frames::euler_from_quat;
use crate::physics::table::tables_from_file;
use crate::physics::{Atmosphere, BodyProperties, FlightContext, Gas};
use crate::simulate::integrator::{crossings, IntegratorSettings, SimError};
use crate::simulate::spec::aero_from_file;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};
use std::collections::HashSet;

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
    /// by the written shot file (readable back as a spec from the truth file's folder). With a
    /// `[scatter]`, its `aero` is the shot's drawn terms and it has no `scatter` (so it reproduces
    /// this shot); the population is in [`TruthFile::population`].
    pub case: SimulationSpec,
    /// Noise-free rows, one per station used.
    pub rows: Vec<TruthRow>,
    /// Air density, kg/m³.
    pub rho: f64,
    /// Speed of sound, m/s.
    pub speed_of_sound: f64,
    /// The population the true terms were drawn from: only for a spec with `[scatter]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub population: Option<Population>,
    /// The true trims away from 0° ([`truth_trims`]; absent for a body about 0°).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub trim: Vec<TruthTrim>,
}

/// A trim of the true `C_m` (the truth file's `trim`), to compare with a fit's `trim` block.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TruthTrim {
    /// Mach number: the mean over the truth rows.
    pub mach: f64,
    /// The trim, deg.
    pub alpha_eq_deg: f64,
    /// `C_mα` there, 1/rad.
    pub cm_alpha: f64,
    /// `C_mqs` there.
    pub cmqs: f64,
    /// `C_mα < 0`.
    pub stable: bool,
    /// Outside the α_t range of the truth rows.
    pub extrapolated: bool,
}

/// The zeros of the true `C_m` in (0°, 180°) at the rows' mean Mach ([`crate::physics::trim`]),
/// by the fit's rule: a moment of α_t powers alone only inside the rows' α_t range (a series about
/// 0° is not a model beyond it), harmonics and tables over the whole circle, `extrapolated` outside
/// the range. Empty when the spec's terms do not build or there are no rows.
pub fn truth_trims(spec: &SimulationSpec, shot: &SyntheticShot) -> Vec<TruthTrim> {
    use crate::physics::trim::{cm_slope, cm_zeros};
    use crate::physics::Coefficient;
    if shot.truth.is_empty() {
        return vec![];
    }
    let Ok(mut aero) = aero_from_file(&shot.aero, spec.mach_ref) else {
        return vec![];
    };
    let Ok(tables) = tables_from_file(&spec.tables) else {
        return vec![];
    };
    aero.tables = tables;
    let n = shot.truth.len() as f64;
    let mach = shot.truth.iter().map(|r| r.mach).sum::<f64>() / n;
    let (lo, hi) = shot
        .truth
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), r| {
            (a.min(r.alpha_t_deg), b.max(r.alpha_t_deg))
        });
    let whole_circle = aero.table(Coefficient::Cm).is_some()
        || aero
            .terms
            .iter()
            .any(|t| t.coefficient == Coefficient::Cm && !t.alpha_form.is_power());
    cm_zeros(&aero, mach)
        .into_iter()
        .filter_map(|a| {
            let deg = a.to_degrees();
            let inside = (lo..=hi).contains(&deg);
            (whole_circle || inside).then(|| {
                let slope = cm_slope(&aero, a, mach);
                TruthTrim {
                    mach,
                    alpha_eq_deg: deg,
                    cm_alpha: slope,
                    cmqs: aero.coefficient(Coefficient::Cmqs, a, mach),
                    stable: slope < 0.0,
                    extrapolated: !inside,
                }
            })
        })
        .collect()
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
    /// The true aerodynamic terms of the shot: the spec's `[aero]`, or drawn about them from its
    /// `[scatter]`.
    pub aero: AeroTermsFile,
    /// The population of the drawn terms (`None` without `[scatter]`).
    pub population: Option<Population>,
    /// Air density, kg/m³.
    pub rho_kg_m3: f64,
    /// Speed of sound, m/s.
    pub speed_of_sound_m_s: f64,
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

/// Simulate a shot: its true aerodynamics (drawn from `[scatter]` if any), station crossings,
/// noise-free values, seeded noise, missing cells, outliers.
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
    let stations = stations_used(spec, facility)?;
    let (missing, outliers) = special_cells(spec, facility, &stations)?;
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
    let (aero, population) = spec.true_aero()?;
    let (ctx, truth) = fly(spec, &aero, facility, &stations)?;
    let rows = measure(spec, &sigma, &truth, &missing, &outliers);
    Ok(SyntheticShot {
        id: spec.id.clone(),
        facility_name: facility.name.clone(),
        sigma,
        measure_roll: spec.measure_roll,
        rows,
        truth,
        aero,
        population,
        rho_kg_m3: ctx.density_kg_m3,
        speed_of_sound_m_s: ctx.speed_of_sound_m_s,
    })
}

/// The stations a spec uses, in downrange order (all of the facility's, or those it lists), the
/// initial state upstream of the first.
fn stations_used<'f>(
    spec: &SimulationSpec,
    facility: &'f Facility,
) -> Result<Vec<&'f crate::input::Station>, SynthError> {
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
                            facility.path().display()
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

    Ok(stations)
}

/// A cell of the measured table: (station index, channel).
type Cell = (usize, Channel);
/// An outlier: its cell and the offset added to the measurement (m or deg).
type Outlier = (usize, Channel, f64);

/// The spec's missing cells and outliers `(station index, channel[, offset])`, checked against the
/// stations used.
fn special_cells(
    spec: &SimulationSpec,
    facility: &Facility,
    stations: &[&crate::input::Station],
) -> Result<(HashSet<Cell>, Vec<Outlier>), SynthError> {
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

    Ok((missing, outliers))
}

/// The flight through the stations with the true terms `aero`: the flight context, and the true
/// state at each station.
fn fly(
    spec: &SimulationSpec,
    aero: &AeroTermsFile,
    facility: &Facility,
    stations: &[&crate::input::Station],
) -> Result<(FlightContext, Vec<TruthRow>), SynthError> {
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
    let mut aero = aero_from_file(aero, spec.mach_ref).map_err(|e| spec.err("aero", e))?;
    aero.tables = tables_from_file(&spec.tables).map_err(|e| spec.err("tables", e))?;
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

    Ok((ctx, truth))
}

/// The measured table: the truth plus noise, six draws per station in table order, always (see
/// the module page), then the missing cells dropped and the outliers offset.
fn measure(
    spec: &SimulationSpec,
    sigma: &Sigma,
    truth: &[TruthRow],
    missing: &HashSet<(usize, Channel)>,
    outliers: &[(usize, Channel, f64)],
) -> Vec<MeasuredRow> {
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
    for &(i, c, offset) in outliers {
        let slot = rows[i].slot(c);
        if let Some(v) = slot {
            *v = if c.is_angle() {
                wrap_deg(*v + offset)
            } else {
                *v + offset
            };
        }
    }

    rows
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
