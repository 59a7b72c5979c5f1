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
            },
            mach_range: fit.mach_range,
            alpha_t_range_deg: fit.alpha_t_range_deg,
            notes: vec![],
            uncertainty: None,
        }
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
        Some(StabilitySource {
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
            },
            mach_range: g.mach_range,
            alpha_t_range_deg: g.alpha_t_range_deg,
            notes,
        })
    }

    /// Whether `(A, M)` lies outside what the data covered: an amplitude above the largest
    /// measured α_t (a planar cycle of amplitude A passes through every α_t ≤ A) or a Mach number
    /// outside the stations' range.
    pub fn extrapolated(&self, amplitude_deg: f64, mach: f64) -> bool {
        amplitude_deg > self.alpha_t_range_deg[1] + GRID_EPS || !self.covers_mach(mach)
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
