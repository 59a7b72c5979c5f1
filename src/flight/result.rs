//! A flight's result: the nominal 6-DoF, its energy-method envelope with the delta-method band,
//! the sampled flights' distribution of the amplitude at the stop, the similitude table and the
//! warnings (`flight.json`, `flight.csv`).

use super::envelope::{energy_envelope, EnergyEnvelope};
use super::sim::{fly, FlightError, Trajectory, TrajectoryPoint};
use super::similitude::{similitude, RangeShot, SimilitudeRow};
use super::{Entry, FlightAero, Planet, Stop, Vehicle};
use crate::analysis::coefficients::{FittedCoefficients, TermValue};
use crate::analysis::envelope::Extremum;
use crate::analysis::stability::answer::{draws, quantile, sampling_factor};
use crate::analysis::stability::source::StabilitySource;
use crate::fit::config::TermKey;
use crate::fit::result::group::{GroupFitResult, Uncertainty};
use crate::fit::FitResult;
use crate::input::SettingError;
use crate::physics::table::Table;
use crate::physics::{AeroModel, Term};
use nalgebra::DVector;
use rayon::prelude::*;
use serde::Serialize;

/// The normal quantile of 95 % (one-sided), for the 5–95 % band of the delta method.
const Z_95_ONE_SIDED: f64 = 1.644_853_626_951_472_2;

/// Most trajectory rows written into `flight.json` (every accepted step goes to `flight.csv`):
/// 4000 rows resolve every pitch cycle of a 300-cycle entry more than ten times over.
pub const JSON_TRAJECTORY_ROWS: usize = 4000;

/// Mach points of the sampled band along the flight, evenly spaced in ln M (120: a point every
/// 2.5 % of Mach on a Mach 30 → 1.5 entry, closer than the peaks near the stop).
pub const BAND_POINTS: usize = 120;

/// Median trough/peak ratio of α_t above which the motion counts as non-planar (0.2: the smaller
/// epicyclic arm a fifth of the larger changes the planar effective damping's weights by a few
/// per cent; a circular motion has 1).
pub const PLANAR_TROUGH_RATIO: f64 = 0.2;

/// Ratio of the 6-DoF amplitude at the stop to the energy-method envelope above which the stop's
/// amplitude is said not to be the free oscillation the envelope predicts (2: the envelope and the
/// peaks agree within a few per cent while the oscillation dominates — `tests/flight.rs`).
pub const FORCED_OFFSET_RATIO: f64 = 2.0;

/// Fewest samples for a distribution (the 5 and 95 % points from at least ~5 samples beyond each).
pub const MIN_SAMPLES: usize = 100;

/// How the flight is asked.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FlightSettings {
    /// Sampled re-flights of the aerodynamic terms (0: the nominal flight only).
    pub samples: usize,
    /// Seed of the draws (sample `s` uses stream `s`, whatever the thread count).
    pub seed: u64,
}

impl FlightSettings {
    /// `samples` is 0 (the nominal flight only) or at least [`MIN_SAMPLES`].
    pub fn validate(&self) -> Result<(), SettingError> {
        if self.samples > 0 && self.samples < MIN_SAMPLES {
            return Err(SettingError::new(
                "samples",
                format!(
                    "expected 0 or at least {MIN_SAMPLES} (the 5 and 95 % points need them), found {}",
                    self.samples
                ),
            ));
        }
        Ok(())
    }
}

/// A flight to fly: everything resolved.
#[derive(Debug, Clone, PartialEq)]
pub struct FlightCase {
    /// Name (the flight file's stem).
    pub name: String,
    /// The vehicle.
    pub vehicle: Vehicle,
    /// The planet.
    pub planet: Planet,
    /// The entry.
    pub entry: Entry,
    /// The stop.
    pub stop: Stop,
    /// The aerodynamics.
    pub aero: FlightAero,
    /// The range shots behind the aerodynamics (empty for inline terms).
    pub range_shots: Vec<RangeShot>,
}

impl FlightAero {
    /// The aerodynamics of a stability source, its model held at the data's Mach interval.
    pub fn of_source(source: String, stability: StabilitySource) -> Self {
        let c = &stability.model.coefficients;
        let model = model_of(c, &c.values(), Some(stability.mach_range));
        FlightAero {
            source,
            model,
            stability,
        }
    }

    /// The aerodynamics of a single fit.
    pub fn of_fit(source: String, fit: &FitResult) -> Self {
        Self::of_source(source, StabilitySource::of_fit(fit))
    }

    /// The aerodynamics of a group fit with the shared terms' `uncertainty`.
    pub fn of_group(source: String, g: &GroupFitResult, uncertainty: Uncertainty) -> Option<Self> {
        StabilitySource::of_group(g, uncertainty).map(|s| Self::of_source(source, s))
    }

    /// Inline terms (no covariance), valid over `mach_range` (held at its ends outside it) and up to
    /// `alpha_t_max_deg`; the stability model carries the vehicle's body.
    pub fn inline(
        model: AeroModel,
        mach_range: Option<[f64; 2]>,
        alpha_t_max_deg: f64,
        vehicle: &Vehicle,
    ) -> Self {
        let mut terms: Vec<TermValue> = model
            .terms
            .iter()
            .map(|t| TermValue {
                key: TermKey::of_form(t.coefficient, t.alpha_form, t.alpha_power, t.mach_power),
                value: t.value,
                sigma: None,
            })
            .collect();
        for t in &model.tables {
            for (k, v) in t.values.iter().enumerate() {
                terms.push(TermValue {
                    key: TermKey::knot_of(&t.grid, k),
                    value: *v,
                    sigma: None,
                });
            }
        }
        let n = terms.len();
        let coefficients = FittedCoefficients {
            mach_ref: model.mach_ref,
            terms,
            covariance: nalgebra::DMatrix::zeros(n, n),
            tables: model.tables.iter().map(|t| t.grid.clone()).collect(),
        };
        let stability = StabilitySource {
            name: "inline".into(),
            kind: crate::analysis::stability::source::FitKind::Shot,
            model: crate::analysis::stability::StabilityModel {
                coefficients,
                body: crate::analysis::stability::StabilityBody {
                    mass_kg: vehicle.mass_kg,
                    diameter_m: vehicle.diameter_m,
                    iyy_kg_m2: vehicle.iyy_kg_m2,
                },
                density_kg_m3: 0.0,
                about_rad: None,
            },
            mach_range: mach_range.unwrap_or([0.0, f64::INFINITY]),
            alpha_t_range_deg: [0.0, alpha_t_max_deg],
            notes: vec![],
            uncertainty: None,
            about: None,
        };
        FlightAero {
            source: "inline terms".into(),
            model,
            stability,
        }
    }

    /// The trim the flight's amplitude is measured about, rad: the source's stable trim away from
    /// 0° ([`StabilitySource::about_the_data`]), `None` for a body that oscillates about 0°.
    pub fn trim_rad(&self) -> Option<f64> {
        self.stability.model.about_rad.filter(|a| *a != 0.0)
    }

    /// Whether the terms carry any covariance (the sampling needs one).
    pub fn has_covariance(&self) -> bool {
        self.stability
            .model
            .coefficients
            .covariance
            .iter()
            .any(|v| *v != 0.0 && v.is_finite())
    }
}

/// The aerodynamic model of fitted terms with the term values `values` (in the terms' order).
pub fn model_of(
    c: &FittedCoefficients,
    values: &[f64],
    mach_limits: Option<[f64; 2]>,
) -> AeroModel {
    let terms = c
        .terms
        .iter()
        .zip(values)
        .filter(|(t, _)| t.key.knot.is_none())
        .map(|(t, &value)| Term {
            coefficient: t.key.coefficient,
            alpha_form: t.key.alpha_form,
            alpha_power: t.key.alpha_power,
            mach_power: t.key.mach_power,
            value,
        })
        .collect();
    let tables = c
        .tables
        .iter()
        .map(|g| {
            let v = (0..g.n_knots())
                .map(|k| {
                    let key = TermKey::knot_of(g, k);
                    c.terms
                        .iter()
                        .position(|t| t.key == key)
                        .map_or(0.0, |i| values[i])
                })
                .collect();
            Table::new(g.clone(), v)
        })
        .collect();
    AeroModel {
        mach_ref: c.mach_ref,
        terms,
        tables,
        mach_limits,
    }
}

/// One peak of the amplitude: of α_t, or of `|α_t − α_eq|` about a trim.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PeakRow {
    /// Time, s.
    pub t_s: f64,
    /// Mach number.
    pub mach: f64,
    /// α_t there, deg.
    pub alpha_t_deg: f64,
    /// The trim there, deg (a flight about a trim).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub alpha_eq_deg: Option<f64>,
    /// The amplitude about the trim, `|α_t − α_eq|`, deg (a flight about a trim: its peaks are
    /// the peaks of this).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub about_trim_deg: Option<f64>,
}

impl PeakRow {
    /// The peak of `traj` at `e`.
    fn of(traj: &Trajectory, e: &Extremum) -> Self {
        let a = e.alpha_t_rad.to_degrees();
        let at = traj.point_at(e.t_s);
        match at.alpha_eq_deg {
            Some(eq) => PeakRow {
                t_s: e.t_s,
                mach: e.mach,
                alpha_t_deg: eq + a.copysign(at.alpha_t_deg - eq),
                alpha_eq_deg: Some(eq),
                about_trim_deg: Some(a),
            },
            None => PeakRow {
                t_s: e.t_s,
                mach: e.mach,
                alpha_t_deg: a,
                alpha_eq_deg: None,
                about_trim_deg: None,
            },
        }
    }

    /// The amplitude this peak marks, deg: about the trim, or α_t.
    pub fn amplitude_deg(&self) -> f64 {
        self.about_trim_deg.unwrap_or(self.alpha_t_deg)
    }
}

/// One point of the energy-method envelope with its delta-method band.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct EnvelopeRow {
    /// Time, s.
    pub t_s: f64,
    /// Mach number.
    pub mach: f64,
    /// Altitude, m.
    pub altitude_m: f64,
    /// Predicted amplitude, deg.
    pub amplitude_deg: f64,
    /// Its 5 % point by the delta method, deg.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub p05_deg: Option<f64>,
    /// Its 95 % point by the delta method, deg.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub p95_deg: Option<f64>,
}

/// The sampled flights' amplitude band at one Mach number.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BandRow {
    /// Mach number.
    pub mach: f64,
    /// 5 % point of the peak amplitude, deg.
    pub p05_deg: f64,
    /// Median, deg.
    pub median_deg: f64,
    /// 95 % point, deg.
    pub p95_deg: f64,
}

/// The flight at its stop.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StopResult {
    /// The stop in words.
    pub condition: String,
    /// Time, s.
    pub t_s: f64,
    /// Mach number.
    pub mach: f64,
    /// Altitude, m.
    pub altitude_m: f64,
    /// Amplitude at the stop: the last peak before it (of α_t, or of `|α_t − α_eq|` about a
    /// trim), deg (`None` without a peak).
    pub amplitude_deg: Option<f64>,
    /// The trim at the stop, deg (a flight about a trim).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub alpha_eq_deg: Option<f64>,
    /// Mach number of that peak.
    pub amplitude_mach: Option<f64>,
    /// The energy-method envelope at that peak, deg.
    pub envelope_deg: Option<f64>,
    /// The envelope's delta-method 5 and 95 % points there, deg.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub delta_p05_deg: Option<f64>,
    /// See `delta_p05_deg`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub delta_p95_deg: Option<f64>,
    /// The sampled flights' amplitude at the stop: median, deg.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub median: Option<f64>,
    /// 5 % point, deg.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub p05: Option<f64>,
    /// 95 % point, deg.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub p95: Option<f64>,
    /// Sampled flights flown to the stop.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub samples: Option<usize>,
}

/// The result of `rangefit flight`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FlightResult {
    /// Tool and version.
    pub tool: String,
    /// The flight's name.
    pub name: String,
    /// The aerodynamic source.
    pub aero_source: String,
    /// Its Mach interval (the coefficients are held at its ends outside it).
    pub aero_mach_range: [f64; 2],
    /// Its largest measured α_t, deg.
    pub aero_alpha_t_max_deg: f64,
    /// The stable trim the amplitude is about (the source's, at its mean Mach), deg: `None` for a
    /// body that oscillates about α_t = 0.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub alpha_eq_deg: Option<f64>,
    /// The atmosphere in words.
    pub atmosphere: String,
    /// The vehicle.
    pub vehicle: Vehicle,
    /// The entry.
    pub entry: Entry,
    /// The seed and number of samples.
    pub samples: usize,
    /// Seed.
    pub seed: u64,
    /// The nominal flight (thinned to [`JSON_TRAJECTORY_ROWS`]; every step is in `flight.csv`).
    pub trajectory: Vec<TrajectoryPoint>,
    /// Every peak of the amplitude (of α_t, or of `|α_t − α_eq|` about a trim).
    pub peaks: Vec<PeakRow>,
    /// Time from which the oscillation is adiabatic, s.
    pub adiabatic_from_t_s: Option<f64>,
    /// The energy-method envelope (thinned as the trajectory).
    pub envelope: Vec<EnvelopeRow>,
    /// The sampled flights' band of the peak amplitude along Mach (with `--samples`).
    pub sampled_band: Vec<BandRow>,
    /// At the stop.
    pub stop: StopResult,
    /// Range shots against the flight.
    pub similitude: Vec<SimilitudeRow>,
    /// The range shots behind the aerodynamics.
    pub range_shots: Vec<RangeShot>,
    /// What the reader must know.
    pub warnings: Vec<String>,
    /// The full nominal trajectory (for `flight.csv` and the figures).
    #[serde(skip)]
    pub full: Trajectory,
}

/// Why a flight could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FlightRunError {
    /// The nominal flight failed.
    #[error("the nominal flight: {0}")]
    Nominal(#[from] FlightError),
    /// Samples asked of an aerodynamic source without covariance.
    #[error("--samples needs the terms' covariance, and the aerodynamic source ({0}) has none: give a fit or group result, or fly without --samples")]
    NoCovariance(String),
}

/// A sampled flight: its amplitude at the stop (deg) and its peak amplitude at each band Mach.
type SampledFlight = (Option<f64>, Vec<Option<f64>>);

/// Every `k`-th of `v` and its last, at most `rows` in all.
fn thin<T: Copy>(v: &[T], rows: usize) -> Vec<T> {
    if v.len() <= rows || rows < 2 {
        return v.to_vec();
    }
    let k = v.len().div_ceil(rows - 1);
    let mut out: Vec<T> = v.iter().step_by(k).copied().collect();
    if !(v.len() - 1).is_multiple_of(k) {
        out.push(v[v.len() - 1]);
    }
    out
}

/// The amplitude of `traj`'s peaks at `mach` (linear between the peaks around it), deg.
fn peak_amplitude_at(traj: &Trajectory, mach: f64) -> Option<f64> {
    traj.peaks.windows(2).find_map(|w| {
        let (a, b) = (&w[0], &w[1]);
        ((a.mach - mach) * (b.mach - mach) <= 0.0 && a.mach != b.mach).then(|| {
            let f = (mach - a.mach) / (b.mach - a.mach);
            (a.alpha_t_rad + (b.alpha_t_rad - a.alpha_t_rad) * f).to_degrees()
        })
    })
}

/// The nominal flight of `case`, about the source's trim when it has one; the error of a trim
/// lost along the way (the flight is then measured about α_t = 0).
fn nominal_flight(case: &FlightCase) -> Result<(Trajectory, Option<FlightError>), FlightError> {
    let aero = &case.aero;
    let nominal = fly(
        &case.vehicle,
        &case.planet,
        &aero.model,
        &case.entry,
        &case.stop,
    )?;
    Ok(match aero.trim_rad() {
        Some(a) => match nominal.clone().about_trim(&aero.model, a) {
            Ok(t) => (t, None),
            Err(e) => (nominal, Some(e)),
        },
        None => (nominal, None),
    })
}

/// What the sampled flights give.
#[derive(Default)]
struct Sampled {
    /// The band of the peak amplitude along Mach.
    band: Vec<BandRow>,
    /// Each sampled flight's amplitude at the stop, ascending, deg.
    at_stop: Vec<f64>,
    /// How many did not reach the stop, when some did not.
    warning: Option<String>,
}

/// The flights of `settings.samples` draws of the terms from their covariance (in parallel, each
/// from its own stream of the seed, collected in sample order), each measured as the nominal
/// flight `traj` is (about its own drawn trim when `traj` is about a trim).
fn sampled_flights(
    case: &FlightCase,
    settings: &FlightSettings,
    traj: &Trajectory,
    env: &EnergyEnvelope,
    progress: &(dyn Fn() + Sync),
) -> Sampled {
    if settings.samples == 0 {
        return Sampled::default();
    }
    let aero = &case.aero;
    let about = aero.trim_rad().filter(|_| traj.is_about_trim());
    let c = &aero.stability.model.coefficients;
    let l = sampling_factor(&c.covariance);
    let c_hat = DVector::from_vec(c.values());
    let z = draws(settings.seed, settings.samples, l.ncols());
    let env_start = env.points.first().map_or(entry_mach(traj), |p| p.mach);
    // Even in ln M: as dense near the stop, where the data are, as at entry.
    let (l0, l1) = (env_start.ln(), traj.end().mach.ln());
    let grid: Vec<f64> = (0..BAND_POINTS)
        .map(|i| (l0 + (l1 - l0) * i as f64 / (BAND_POINTS - 1) as f64).exp())
        .collect();
    let flown: Vec<Result<SampledFlight, FlightError>> = z
        .par_iter()
        .map(|zs| {
            let v = &c_hat + &l * DVector::from_column_slice(zs);
            let model = model_of(c, v.as_slice(), aero.model.mach_limits);
            let flown = fly(&case.vehicle, &case.planet, &model, &case.entry, &case.stop);
            let r = flown.and_then(|t| match about {
                Some(a) => t.about_trim(&model, a),
                None => Ok(t),
            });
            let r = r.map(|t| {
                let end = t.last_peak().map(|p| p.alpha_t_rad.to_degrees());
                let at = grid.iter().map(|&m| peak_amplitude_at(&t, m)).collect();
                (end, at)
            });
            progress();
            r
        })
        .collect();
    let failed = flown.iter().filter(|r| r.is_err()).count();
    let warning = flown.iter().find_map(|r| r.as_ref().err()).map(|first| {
        format!(
            "{failed} of {} sampled flights did not reach the stop (the first: {first}); the distribution is of the others",
            settings.samples
        )
    });
    let ok: Vec<&SampledFlight> = flown.iter().filter_map(|r| r.as_ref().ok()).collect();
    let mut at_stop: Vec<f64> = ok.iter().filter_map(|r| r.0).collect();
    at_stop.sort_by(f64::total_cmp);
    let mut band = vec![];
    for (i, &m) in grid.iter().enumerate() {
        let mut a: Vec<f64> = ok.iter().filter_map(|r| r.1[i]).collect();
        if a.len() * 2 < ok.len() || a.is_empty() {
            continue;
        }
        a.sort_by(f64::total_cmp);
        band.push(BandRow {
            mach: m,
            p05_deg: quantile(&a, 0.05),
            median_deg: quantile(&a, 0.5),
            p95_deg: quantile(&a, 0.95),
        });
    }
    Sampled {
        band,
        at_stop,
        warning,
    }
}

/// Fly `case`: the nominal flight, its envelope, and with `settings.samples` the sampled flights
/// (in parallel, each from its own stream of the seed, collected in sample order).
pub fn fly_all(
    case: &FlightCase,
    settings: &FlightSettings,
    progress: &(dyn Fn() + Sync),
) -> Result<FlightResult, FlightRunError> {
    let FlightCase {
        vehicle,
        planet,
        entry,
        stop,
        aero,
        ..
    } = case;
    if settings.samples > 0 && !aero.has_covariance() {
        return Err(FlightRunError::NoCovariance(aero.source.clone()));
    }
    let (traj, lost) = nominal_flight(case)?;
    let env = energy_envelope(&traj, aero, vehicle);
    let mut warnings = warnings_of(case, &traj, &env);
    if let Some(e) = lost {
        warnings.insert(
            0,
            format!("{e}: the amplitudes are of α_t, not about the trim"),
        );
    }
    let sampled = sampled_flights(case, settings, &traj, &env, progress);
    warnings.extend(sampled.warning);
    let (band, sampled_stop) = (sampled.band, sampled.at_stop);

    let end = *traj.end();
    let last = traj.last_peak().copied();
    let env_at_peak = last.and_then(|p| {
        env.points
            .iter()
            .rev()
            .find(|e| e.t_s <= p.t_s + 1e-9)
            .copied()
    });
    let band_of = |e: &super::envelope::EnvelopePoint, z: f64| {
        e.sigma_ln.map(|s| e.amplitude_deg * (z * s).exp())
    };
    let has_samples = !sampled_stop.is_empty();
    let stop_result = StopResult {
        condition: stop.words(),
        t_s: end.t_s,
        mach: end.mach,
        altitude_m: end.altitude_m,
        amplitude_deg: last.map(|p| p.alpha_t_rad.to_degrees()),
        alpha_eq_deg: end.alpha_eq_deg,
        amplitude_mach: last.map(|p| p.mach),
        envelope_deg: env_at_peak.map(|e| e.amplitude_deg),
        delta_p05_deg: env_at_peak.and_then(|e| band_of(&e, -Z_95_ONE_SIDED)),
        delta_p95_deg: env_at_peak.and_then(|e| band_of(&e, Z_95_ONE_SIDED)),
        median: has_samples.then(|| quantile(&sampled_stop, 0.5)),
        p05: has_samples.then(|| quantile(&sampled_stop, 0.05)),
        p95: has_samples.then(|| quantile(&sampled_stop, 0.95)),
        samples: (settings.samples > 0).then_some(sampled_stop.len()),
    };
    warnings.extend(offset_warning(&traj, aero, vehicle, &stop_result));
    let envelope: Vec<EnvelopeRow> = env
        .points
        .iter()
        .map(|e| EnvelopeRow {
            t_s: e.t_s,
            mach: e.mach,
            altitude_m: e.altitude_m,
            amplitude_deg: e.amplitude_deg,
            p05_deg: band_of(e, -Z_95_ONE_SIDED),
            p95_deg: band_of(e, Z_95_ONE_SIDED),
        })
        .collect();
    Ok(FlightResult {
        tool: format!("rangefit {}", env!("CARGO_PKG_VERSION")),
        name: case.name.clone(),
        aero_source: aero.source.clone(),
        aero_mach_range: aero.stability.mach_range,
        aero_alpha_t_max_deg: aero.stability.alpha_t_range_deg[1],
        alpha_eq_deg: traj
            .is_about_trim()
            .then(|| aero.trim_rad().map(f64::to_degrees))
            .flatten(),
        atmosphere: planet.atmosphere.describe(),
        vehicle: *vehicle,
        entry: *entry,
        samples: settings.samples,
        seed: settings.seed,
        trajectory: thin(&traj.points, JSON_TRAJECTORY_ROWS),
        peaks: traj.peaks.iter().map(|p| PeakRow::of(&traj, p)).collect(),
        adiabatic_from_t_s: env.adiabatic_from_t_s,
        envelope: thin(&envelope, JSON_TRAJECTORY_ROWS),
        sampled_band: band,
        stop: stop_result,
        similitude: similitude(&case.range_shots, &traj, aero, vehicle),
        range_shots: case.range_shots.clone(),
        warnings,
        full: traj,
    })
}

fn entry_mach(traj: &Trajectory) -> f64 {
    traj.points.first().map_or(0.0, |p| p.mach)
}

/// Why the 6-DoF amplitude at the stop exceeds the energy-method envelope by more than
/// [`FORCED_OFFSET_RATIO`], when it does: the oscillation has decayed to the quasi-steady offset
/// with which the body follows its turning flight path. Balancing the moment of that offset
/// against the damping moment of the turn rate γ̇ gives
/// `δ ≈ |C_mqs| |γ̇| D / (2V |C_mα|)` (Murphy, BRL Report 1216, 1963, the yaw of repose; the
/// sum `C_mqs` stands for `C_mq`, as the fit gives only the sum), with γ̇ the mean rate between
/// the last two peaks.
fn offset_warning(
    traj: &Trajectory,
    aero: &FlightAero,
    vehicle: &Vehicle,
    stop: &StopResult,
) -> Option<String> {
    let (a, e) = (stop.amplitude_deg?, stop.envelope_deg?);
    if !(a > FORCED_OFFSET_RATIO * e && e > 0.0) {
        return None;
    }
    let [prev, last] = traj.peaks.get(traj.peaks.len().checked_sub(2)?..)? else {
        return None;
    };
    let (p, q) = (traj.point_at(prev.t_s), traj.point_at(last.t_s));
    let rate = (q.flight_path_deg - p.flight_path_deg).to_radians() / (q.t_s - p.t_s);
    let eq = q.alpha_eq_deg.unwrap_or(0.0).to_radians();
    let m = &aero.model;
    let cma = crate::physics::trim::cm_slope(m, eq, q.mach);
    let cmqs = m.coefficient(crate::physics::Coefficient::Cmqs, eq, q.mach);
    let delta = (cmqs * rate * vehicle.diameter_m / (2.0 * q.speed_m_s * cma))
        .abs()
        .to_degrees();
    Some(format!(
        "the 6-DoF amplitude at the stop ({a:.3}°) is {:.1}× the energy-method envelope ({e:.3}°): the oscillation has decayed to the size of the quasi-steady offset with which the body follows its turning flight path (≈ {delta:.3}° = |C_mqs γ̇ D / (2V C_mα)|, γ̇ = {:.2}°/s), which the energy method leaves out; the 6-DoF peaks are the prediction",
        a / e,
        rate.to_degrees()
    ))
}

/// Where the flight left what the aerodynamic data covered, and what else the reader must know.
fn warnings_of(case: &FlightCase, traj: &Trajectory, env: &EnergyEnvelope) -> Vec<String> {
    let mut w = vec![];
    let src = &case.aero.stability;
    let [lo, hi] = case.aero.model.mach_limits.unwrap_or([0.0, f64::INFINITY]);
    let above: Vec<&TrajectoryPoint> = traj.points.iter().filter(|p| p.mach > hi).collect();
    if let Some(last) = above.last() {
        w.push(format!(
            "the flight is above the aerodynamic data's Mach range ({lo:.2}–{hi:.2}) from entry to t = {:.1} s (Mach {:.1} to {hi:.2}): the coefficients are held at their Mach {hi:.2} values there",
            last.t_s,
            traj.points[0].mach
        ));
    }
    if let Some(first) = traj.points.iter().find(|p| p.mach < lo) {
        w.push(format!(
            "the flight is below the aerodynamic data's Mach range from t = {:.1} s (Mach {lo:.2}): the coefficients are held at their Mach {lo:.2} values",
            first.t_s
        ));
    }
    let [a_min, a_max] = src.alpha_t_range_deg;
    if let Some(p) = traj.points.iter().find(|p| p.alpha_t_deg > a_max) {
        w.push(format!(
            "α_t exceeds the largest α_t the data measured ({a_max:.1}°) at t = {:.1} s (Mach {:.2}): the model is extrapolated there",
            p.t_s, p.mach
        ));
    }
    // About a trim the data bound α_t from below as well.
    let below = |p: &&TrajectoryPoint| p.alpha_eq_deg.is_some() && p.alpha_t_deg < a_min;
    if let Some(p) = traj.points.iter().find(below) {
        w.push(format!(
            "α_t falls below the smallest α_t the data measured ({a_min:.1}°) at t = {:.1} s (Mach {:.2}): the model is extrapolated there",
            p.t_s, p.mach
        ));
    }
    match (env.adiabatic_from_t_s, env.points.is_empty()) {
        (None, _) => w.push("the oscillation never becomes adiabatic (|ω̇|/ω² stays above the limit, or the vehicle is statically unstable): no energy-method envelope".into()),
        (Some(t), true) => w.push(format!("no α_t peak after the oscillation became adiabatic (t = {t:.1} s): no energy-method envelope")),
        _ => {}
    }
    if let Some(start) = env.points.first().map(|p| p.t_s) {
        // Planarity: each trough against the peak before it, over the enveloped part.
        let mut ratios: Vec<f64> = traj
            .troughs
            .iter()
            .filter(|t| t.t_s > start)
            .filter_map(|t| {
                let p = traj.peaks.iter().rev().find(|p| p.t_s < t.t_s)?;
                (p.alpha_t_rad > 0.0).then(|| t.alpha_t_rad / p.alpha_t_rad)
            })
            .collect();
        if !ratios.is_empty() {
            ratios.sort_by(f64::total_cmp);
            let median = quantile(&ratios, 0.5);
            if median > PLANAR_TROUGH_RATIO {
                w.push(format!(
                    "the motion is not planar (α_t's troughs are {:.0} % of its peaks, median): the energy-method envelope uses the planar effective damping, which a coning motion does not have; read it as an approximation and the 6-DoF peaks as the prediction",
                    100.0 * median
                ));
            }
        }
    }
    if traj.peaks.is_empty() {
        let what = if traj.is_about_trim() {
            "|α_t − α_eq|"
        } else {
            "α_t"
        };
        w.push(format!(
            "{what} has no peak along the flight: no amplitude at the stop"
        ));
    }
    let fr = case.vehicle.inertia_factor();
    let rr = src.model.body.inertia_factor();
    if (fr / rr).max(rr / fr) > super::similitude::MATCH_FACTOR {
        w.push(format!(
            "the vehicle's mD²/2I ({fr:.2}) differs from the range model's ({rr:.2}): the damping weighs differently in ξ in flight than in the range"
        ));
    }
    w
}

impl FlightResult {
    /// Every step of the nominal flight as CSV.
    pub fn to_csv(&self) -> String {
        // A flight about a trim adds the trim as a last column (files about 0° keep their form).
        let about = self.full.is_about_trim();
        let mut s = String::from(
            "t_s,altitude_m,speed_m_s,mach,dynamic_pressure_pa,alpha_t_deg,flight_path_deg,density_kg_m3,range_m",
        );
        s.push_str(if about { ",alpha_eq_deg\n" } else { "\n" });
        for p in &self.full.points {
            s.push_str(&format!(
                "{},{},{},{},{},{},{},{},{}",
                p.t_s,
                p.altitude_m,
                p.speed_m_s,
                p.mach,
                p.dynamic_pressure_pa,
                p.alpha_t_deg,
                p.flight_path_deg,
                p.density_kg_m3,
                p.range_m
            ));
            match p.alpha_eq_deg.filter(|_| about) {
                Some(eq) => s.push_str(&format!(",{eq}\n")),
                None => s.push('\n'),
            }
        }
        s
    }

    /// The answer in words: the amplitude at the stop with its spread.
    pub fn statement(&self) -> String {
        let s = &self.stop;
        let Some(a) = s.amplitude_deg else {
            return format!("no oscillation peak before the stop ({})", s.condition);
        };
        let at = if s.condition.starts_with("altitude") {
            format!("{} (Mach {:.2})", s.condition, s.mach)
        } else {
            format!("{} (altitude {:.1} km)", s.condition, s.altitude_m / 1000.0)
        };
        let peak_mach = s.amplitude_mach.unwrap_or(s.mach);
        let mut t = match s.alpha_eq_deg {
            Some(eq) => format!(
                "amplitude about the trim (α_eq = {eq:.2}° at the stop) at {at}: {a:.2}° (last peak of |α_t − α_eq|, Mach {peak_mach:.2})"
            ),
            None => format!("amplitude at {at}: {a:.2}° (last α_t peak, Mach {peak_mach:.2})"),
        };
        if let (Some(m), Some(lo), Some(hi)) = (s.median, s.p05, s.p95) {
            t.push_str(&format!(
                "; {} sampled flights: median {m:.2}°, 5–95 % {lo:.2}–{hi:.2}°",
                s.samples.unwrap_or(0)
            ));
        }
        if let Some(e) = s.envelope_deg {
            t.push_str(&format!("; energy-method envelope {e:.2}°"));
            if let (Some(lo), Some(hi)) = (s.delta_p05_deg, s.delta_p95_deg) {
                t.push_str(&format!(" (delta method 5–95 % {lo:.2}–{hi:.2}°)"));
            }
        }
        t
    }
}
