//! What a shot report shows, computed once from the fit and the measured shot: the dense fitted
//! flight, the model and measured flow angles at the stations, the α_t envelope and the coefficient
//! curves with their 1σ bands.

use super::ReportError;
use crate::analysis::coefficients::FittedCoefficients;
use crate::analysis::envelope::{envelope, Envelope};
use crate::analysis::{
    measured_fixed_plane_angles, measured_flow_angles, sample_flight, time_grid, FlightSample,
    SampledFlight,
};
use crate::fit::result::StationResidual;
use crate::fit::FitResult;
use crate::input::{Channel, Observation, Shot};
use crate::physics::eom::FlowAngles;
use crate::physics::{Coefficient, FlightContext};

/// Samples of the dense fitted curve to begin with; refined until α_t has at least
/// [`SAMPLES_PER_HALF_CYCLE`] samples between consecutive extrema.
pub const DENSE_SAMPLES: usize = 4000;
/// Samples wanted between consecutive α_t extrema (a parabola through 3 of 20 per half cycle is
/// accurate to ~1e-4 of the amplitude).
pub const SAMPLES_PER_HALF_CYCLE: usize = 20;
/// Most dense samples.
pub const MAX_DENSE_SAMPLES: usize = 64_000;
/// Points of each coefficient curve.
pub const CURVE_POINTS: usize = 241;

/// One measured station with the model there.
#[derive(Debug, Clone)]
pub struct StationPoint<'a> {
    /// The observation.
    pub obs: &'a Observation,
    /// Its residuals in the fit, when the fit lists the station.
    pub residual: Option<&'a StationResidual>,
    /// The fitted flight at the station time.
    pub model: FlightSample,
    /// Flow angles of the measured attitude with the fitted velocity (`None` without pitch/yaw).
    pub measured_flow: Option<FlowAngles<f64>>,
    /// Fixed-plane `(α̃, β̃)` of the measured attitude with the fitted velocity, rad.
    pub measured_fixed_plane: Option<(f64, f64)>,
    /// Downrange position for plotting, m: measured X, else the model's.
    pub x_m: f64,
}

/// One coefficient `C(α_t)` at the shot's mean Mach number, with its delta-method 1σ.
#[derive(Debug, Clone)]
pub struct CoefficientCurve {
    /// The coefficient.
    pub coefficient: Coefficient,
    /// α_t grid, deg.
    pub alpha_t_deg: Vec<f64>,
    /// `C` on the grid.
    pub value: Vec<f64>,
    /// 1σ of `C` on the grid (0 where every term is held).
    pub sigma: Vec<f64>,
    /// Names of the terms of this coefficient in the model.
    pub terms: Vec<String>,
    /// Whether any term of this coefficient was fitted (has a σ).
    pub any_free: bool,
}

/// Everything the figures and pages draw.
#[derive(Debug, Clone)]
pub struct ReportData<'a> {
    /// The fit.
    pub fit: &'a FitResult,
    /// The measured shot.
    pub shot: &'a Shot,
    /// Air, body and gravity of the fit.
    pub ctx: FlightContext,
    /// The fitted flight from the initial-state epoch to the last station, densely.
    pub dense: SampledFlight,
    /// Peaks and troughs of the dense α_t.
    pub envelope: Envelope,
    /// The stations, in time order.
    pub stations: Vec<StationPoint<'a>>,
    /// Mean Mach number over the stations (where the coefficient curves are evaluated).
    pub mean_mach: f64,
    /// C_m, C_mqs, C_A, C_N (in that order) vs α_t.
    pub curves: Vec<CoefficientCurve>,
    /// α_t range covered by the shot's stations, deg.
    pub alpha_t_covered_deg: [f64; 2],
    /// A slender-body estimate of the body to set beside the fit (`rangefit report --estimate`).
    pub estimate: Option<crate::analysis::slender::SlenderEstimate>,
    /// The limit-cycle question's amplitude range of the stability pages, deg (`rangefit report
    /// --up-to`, as `rangefit stability --up-to`; `None`: the default, 1.5× the largest measured
    /// α_t).
    pub up_to_deg: Option<f64>,
}

/// Whether a channel is named in a list of channel names (`pitch_deg`, `pitch`, `Pitch`, `x_m`…)
/// or of `station:channel` entries for `station`.
pub fn channel_listed(list: &[String], station: Option<&str>, ch: Channel) -> bool {
    let col = ch.column();
    let stem = col.split('_').next().unwrap_or(col);
    list.iter().any(|entry| {
        let name = match (station, entry.split_once(':')) {
            (Some(s), Some((st, c))) if st == s => c,
            (_, Some(_)) => return false,
            (_, None) => entry.as_str(),
        };
        let n = name.trim().to_ascii_lowercase();
        n == col || n == stem
    })
}

impl<'a> ReportData<'a> {
    /// Simulate the fitted flight and compute what the report shows.
    pub fn new(fit: &'a FitResult, shot: &'a Shot) -> Result<Self, ReportError> {
        let ctx = fit.flight_context();
        let aero = fit.aero_model();
        let t0 = fit.initial_state.t_s;
        let y0 = fit.initial_state.state_vector();
        let mut obs: Vec<&Observation> = shot.observations.iter().filter(|o| o.t_s >= t0).collect();
        obs.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
        if obs.is_empty() {
            return Err(ReportError::NoStations {
                shot: shot.id.clone(),
            });
        }
        let t1 = obs.last().map_or(t0, |o| o.t_s).max(t0 + 1e-9);

        let mut n = DENSE_SAMPLES;
        let (dense, env) = loop {
            let dense = sample_flight(&ctx, &aero, t0, y0, &time_grid(t0, t1, n))?;
            let env = envelope(&dense.samples);
            let extrema = env.peaks.len() + env.troughs.len() + 1;
            if n / extrema >= SAMPLES_PER_HALF_CYCLE || n >= MAX_DENSE_SAMPLES {
                break (dense, env);
            }
            n = (n * 2).min(MAX_DENSE_SAMPLES);
        };

        let times: Vec<f64> = obs.iter().map(|o| o.t_s).collect();
        let at_stations = sample_flight(&ctx, &aero, t0, y0, &times)?;
        let stations: Vec<StationPoint> = obs
            .iter()
            .enumerate()
            .map(|(i, o)| {
                let residual = fit
                    .stations
                    .iter()
                    .find(|r| r.station == o.station && (r.t_s - o.t_s).abs() <= 1e-9)
                    .or_else(|| fit.stations.iter().find(|r| r.station == o.station));
                let model = at_stations.samples[i];
                StationPoint {
                    obs: o,
                    residual,
                    model,
                    measured_flow: measured_flow_angles(o, &at_stations.states[i], &ctx),
                    measured_fixed_plane: measured_fixed_plane_angles(o, &at_stations.states[i]),
                    x_m: o.get(Channel::X).unwrap_or(model.position_m[0]),
                }
            })
            .collect();

        let mean_mach = stations.iter().map(|s| s.model.mach).sum::<f64>() / stations.len() as f64;
        let (lo, hi) = stations
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(lo, hi), s| {
                let a = s.model.alpha_t_rad.to_degrees();
                (lo.min(a), hi.max(a))
            });
        let alpha_t_covered_deg = [lo, hi];
        let dense_max = dense
            .samples
            .iter()
            .map(|s| s.alpha_t_rad.to_degrees())
            .fold(hi, f64::max);
        // A model over the whole circle (harmonic terms, or a trim away from 0°) is drawn over
        // it; a power series to 1.3× the largest α_t flown, never past 180°.
        let a_max = match fit.is_whole_circle() {
            true => 180.0,
            false => (1.3 * dense_max).max(dense_max + 1.0).clamp(2.0, 180.0),
        };
        let curves = [
            Coefficient::Cm,
            Coefficient::Cmqs,
            Coefficient::CA,
            Coefficient::CN,
        ]
        .into_iter()
        .map(|c| coefficient_curve(fit, c, mean_mach, a_max))
        .collect();

        Ok(ReportData {
            fit,
            shot,
            ctx,
            dense,
            envelope: env,
            stations,
            mean_mach,
            curves,
            alpha_t_covered_deg,
            estimate: None,
            up_to_deg: None,
        })
    }

    /// Whether any station measured channel `ch`.
    pub fn measured(&self, ch: Channel) -> bool {
        self.stations.iter().any(|s| s.obs.get(ch).is_some())
    }

    /// Whether channel `ch` of a station was flagged as an outlier.
    pub fn flagged(&self, s: &StationPoint, ch: Channel) -> bool {
        s.residual
            .is_some_and(|r| channel_listed(&r.flagged, None, ch))
    }

    /// Whether channel `ch` of a station was rejected (left out of the fit).
    pub fn rejected(&self, s: &StationPoint, ch: Channel) -> bool {
        s.residual
            .is_some_and(|r| channel_listed(&r.rejected, None, ch))
            || channel_listed(&self.fit.rejected, Some(&s.obs.station), ch)
    }
}

/// `C(α_t)` at Mach `mach` with its delta-method 1σ `√(gᵀΣg)`, `g_j = α_t^a_j (M − M_ref)^b_j`,
/// from the one evaluator [`crate::analysis::coefficients`] (correlations by term key; held terms
/// and terms on a bound add no variance; σ = 0 where every term is held).
pub fn coefficient_curve(
    fit: &FitResult,
    which: Coefficient,
    mach: f64,
    alpha_max_deg: f64,
) -> CoefficientCurve {
    let fitted = FittedCoefficients::of_fit(fit);
    let terms: Vec<_> = fit
        .coefficients
        .iter()
        .filter(|c| c.coefficient == which)
        .collect();
    let mut alpha_t_deg = Vec::with_capacity(CURVE_POINTS);
    let mut value = Vec::with_capacity(CURVE_POINTS);
    let mut sigma = Vec::with_capacity(CURVE_POINTS);
    for i in 0..CURVE_POINTS {
        let a_deg = alpha_max_deg * i as f64 / (CURVE_POINTS - 1) as f64;
        let e = fitted.evaluate(which, a_deg.to_radians(), mach);
        alpha_t_deg.push(a_deg);
        value.push(e.value);
        sigma.push(e.sigma.unwrap_or(0.0));
    }
    CoefficientCurve {
        coefficient: which,
        alpha_t_deg,
        value,
        sigma,
        terms: terms.iter().map(|t| t.name.clone()).collect(),
        any_free: terms.iter().any(|t| t.sigma.is_some()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn channel_names_match_in_their_forms() {
        let l = vec!["pitch_deg".to_string(), "Y".to_string()];
        assert!(channel_listed(&l, None, Channel::Pitch));
        assert!(channel_listed(&l, None, Channel::Y));
        assert!(!channel_listed(&l, None, Channel::Yaw));
        let r = vec!["S003:yaw_deg".to_string()];
        assert!(channel_listed(&r, Some("S003"), Channel::Yaw));
        assert!(!channel_listed(&r, Some("S004"), Channel::Yaw));
    }
}
