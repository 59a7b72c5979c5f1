//! What a stability analysis is made from: one shot's fit or a group's, with the ranges its data
//! covered ([`StabilitySource`]).

use super::{StabilityBody, StabilityModel};
use crate::analysis::coefficients::FittedCoefficients;
use crate::fit::result::group::{GroupFitResult, Uncertainty};
use crate::fit::FitResult;
use serde::{Deserialize, Serialize};

/// Relative spread of `m D²/I_y` or ρ among a group's members above which the analysis notes that
/// it uses the first member's (1 %: the group's shots are then not of one body in one air).
pub const GROUP_SPREAD_NOTE: f64 = 0.01;

/// What a stability analysis was made from: one shot's fit, or a group's.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FitKind {
    /// A single fit (`<id>.fit.json`).
    Shot,
    /// A multiple fit (`<name>.group.json`).
    Group,
}

impl std::fmt::Display for FitKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            FitKind::Shot => "shot",
            FitKind::Group => "group",
        })
    }
}

/// A fit seen by the stability analysis: its model and the ranges its data covered.
#[derive(Debug, Clone, PartialEq)]
pub struct StabilitySource {
    /// Shot id or group name.
    pub name: String,
    /// A shot's fit or a group's.
    pub kind: FitKind,
    /// The model.
    pub model: StabilityModel,
    /// Mach range over the stations.
    pub mach_range: [f64; 2],
    /// Model α_t range at the stations, deg.
    pub alpha_t_range_deg: [f64; 2],
    /// Remarks (e.g. which member's body a group uses).
    pub notes: Vec<String>,
    /// A group's: the covariance of its shared terms the analysis took (`None` for a shot).
    pub uncertainty: Option<Uncertainty>,
    /// The trim the analysis is about and who chose it (`None`: about α_t = 0).
    pub about: Option<About>,
}

/// The trim an analysis is about (the JSON `about`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct About {
    /// The trim `α_eq` at `mach`, deg.
    pub alpha_eq_deg: f64,
    /// Its delta-method 1σ, deg.
    pub sigma_deg: Option<f64>,
    /// The Mach number it is given at (the middle of the stations' range; the trim is followed
    /// in Mach, each table row gives its own).
    pub mach: f64,
    /// `data` (the stable trim inside the measured α_t range) or `user` (`--about`).
    pub from: String,
}

/// Tolerance of the range tests: grid values written with a few digits.
const GRID_EPS: f64 = 1e-9;

impl StabilitySource {
    /// The source of a single-shot fit.
    pub fn of_fit(fit: &FitResult) -> Self {
        StabilitySource {
            name: fit.shot.clone(),
            kind: FitKind::Shot,
            model: StabilityModel {
                coefficients: FittedCoefficients::of_fit(fit),
                body: body_of(fit),
                density_kg_m3: fit.flight_context().density_kg_m3,
                about_rad: None,
            },
            mach_range: fit.mach_range,
            alpha_t_range_deg: fit.alpha_t_range_deg,
            notes: vec![],
            uncertainty: None,
            about: None,
        }
        .about_the_data()
    }

    /// The source of a group fit: its shared terms as `uncertainty` takes them
    /// ([`GroupFitResult::shared_terms`]), with the body and air of its first member.
    pub fn of_group(g: &GroupFitResult, uncertainty: Uncertainty) -> Option<Self> {
        let first = g.members.first()?;
        let body = body_of(first);
        let rho = first.flight_context().density_kg_m3;
        let mut notes = vec![];
        let spread = g.members.iter().any(|m| {
            let b = body_of(m);
            let r = m.flight_context().density_kg_m3;
            (b.inertia_factor() / body.inertia_factor() - 1.0).abs() > GROUP_SPREAD_NOTE
                || (b.area_m2() / b.mass_kg / (body.area_m2() / body.mass_kg) - 1.0).abs()
                    > GROUP_SPREAD_NOTE
                || (r / rho - 1.0).abs() > GROUP_SPREAD_NOTE
        });
        if spread {
            notes.push(format!(
                "the group's shots differ in body or air density by more than {:.0} %: m, D, I_y and ρ are those of its first shot, {}",
                100.0 * GROUP_SPREAD_NOTE,
                first.shot
            ));
        }
        let shared = g.shared_terms(uncertainty);
        if shared.used != uncertainty {
            notes.push(
                "no shot-to-shot scatter was estimated (fewer than two members' single fits give a covariance of the shared terms): the statistical \u{3c3}'s".to_string(),
            );
        }
        Some(
            StabilitySource {
                name: g.name.clone(),
                kind: FitKind::Group,
                uncertainty: Some(shared.used),
                model: StabilityModel {
                    coefficients: FittedCoefficients::new(
                        g.mach_ref,
                        &shared.coefficients,
                        &shared.correlation,
                    )
                    .with_tables(&first.tables),
                    body,
                    density_kg_m3: rho,
                    about_rad: None,
                },
                mach_range: g.mach_range,
                alpha_t_range_deg: g.alpha_t_range_deg,
                notes,
                about: None,
            }
            .about_the_data(),
        )
    }

    /// Whether `(A, M)` lies outside what the data covered: an amplitude above
    /// [`StabilitySource::amplitude_covered_deg`] or a Mach number outside the stations' range.
    pub fn extrapolated(&self, amplitude_deg: f64, mach: f64) -> bool {
        amplitude_deg > self.amplitude_covered_deg() + GRID_EPS || !self.covers_mach(mach)
    }

    /// The largest amplitude the measured α_t covers, deg: about 0° the largest measured α_t (a
    /// planar cycle of amplitude A passes through every α_t ≤ A); about a trim the smaller of its
    /// distances to the two ends of the measured range (a cycle about α_eq reaches α_eq ± A).
    pub fn amplitude_covered_deg(&self) -> f64 {
        let [lo, hi] = self.alpha_t_range_deg;
        match &self.about {
            Some(a) => (hi - a.alpha_eq_deg).min(a.alpha_eq_deg - lo).max(0.0),
            None => hi,
        }
    }

    /// The stable trims of the fitted `C_m` in (0°, 180°) at `mach`, rad, ascending
    /// ([`FittedCoefficients::stable_trims_rad`]).
    pub fn stable_trims_rad(&self, mach: f64) -> Vec<f64> {
        self.model.coefficients.stable_trims_rad(mach)
    }

    /// The middle of the stations' Mach range, where [`About`] is given.
    pub fn mid_mach(&self) -> f64 {
        0.5 * (self.mach_range[0] + self.mach_range[1])
    }

    /// The source about the stable trim its data hold: the stable zero of `C_m` inside the
    /// measured α_t range nearest its middle, if any; else about 0° (the general form when the
    /// model has harmonic terms, the closed forms otherwise).
    pub fn about_the_data(self) -> Self {
        let [lo, hi] = self.alpha_t_range_deg;
        let mid = 0.5 * (lo + hi);
        let trim = self
            .stable_trims_rad(self.mid_mach())
            .into_iter()
            .filter(|r| (lo..=hi).contains(&r.to_degrees()))
            .min_by(|a, b| {
                (a.to_degrees() - mid)
                    .abs()
                    .total_cmp(&(b.to_degrees() - mid).abs())
            });
        match trim {
            Some(t) => self.set_about(t, "data"),
            None => self.about_zero(),
        }
    }

    /// The source about α_t = 0: the general form for a model with harmonic terms, the closed
    /// forms otherwise.
    fn about_zero(mut self) -> Self {
        let harmonic = self
            .model
            .coefficients
            .terms
            .iter()
            .any(|t| t.key.is_harmonic());
        self.model.about_rad = harmonic.then_some(0.0);
        self.about = None;
        self
    }

    /// The source about the trim of `C_m` nearest `deg` (`--about`; 0 for α_t = 0), or why not.
    pub fn about_deg(self, deg: f64) -> Result<Self, String> {
        if !(deg.is_finite() && (0.0..180.0).contains(&deg)) {
            return Err(format!(
                "the trim asked about must be in [0, 180) deg, found {deg}"
            ));
        }
        if deg == 0.0 {
            return Ok(self.about_zero());
        }
        let mach = self.mid_mach();
        let probe = StabilityModel {
            about_rad: Some(deg.to_radians()),
            ..self.model.clone()
        };
        match probe.trim_rad(mach) {
            Some(t) => Ok(self.set_about(t, "user")),
            None => {
                let trims: Vec<String> = self
                    .stable_trims_rad(mach)
                    .iter()
                    .map(|r| format!("{:.2}°", r.to_degrees()))
                    .collect();
                Err(format!(
                    "the fitted C_m has no statically stable trim within {:.0}° of {deg}° at M {mach:.3} (its stable trims there: {})",
                    super::trim::TRIM_FOLLOW_MAX_RAD.to_degrees(),
                    if trims.is_empty() { "none".to_string() } else { trims.join(", ") }
                ))
            }
        }
    }

    fn set_about(mut self, trim_rad: f64, from: &str) -> Self {
        self.model.about_rad = Some(trim_rad);
        let e = self.model.trim_estimate(self.mid_mach());
        self.about = Some(About {
            alpha_eq_deg: e.map_or(trim_rad, |e| e.value).to_degrees(),
            sigma_deg: e.and_then(|e| e.sigma).map(f64::to_degrees),
            mach: self.mid_mach(),
            from: from.to_string(),
        });
        self
    }

    /// Whether `mach` lies within the Mach range of the fit's stations.
    pub fn covers_mach(&self, mach: f64) -> bool {
        mach >= self.mach_range[0] - GRID_EPS && mach <= self.mach_range[1] + GRID_EPS
    }
}

fn body_of(fit: &FitResult) -> StabilityBody {
    StabilityBody {
        mass_kg: fit.body.mass_kg,
        diameter_m: fit.body.diameter_m,
        iyy_kg_m2: fit.body.iyy_kg_m2,
    }
}
