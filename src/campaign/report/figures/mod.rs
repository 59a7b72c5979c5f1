//! The figures of the campaign report, one per file, each a [`Figure`] over [`CampaignData`].

mod amplitude;
mod coefficients;
mod tables;
mod trims;

use super::data::CampaignData;
// Colour and marker of the `i`-th shot.
use crate::report::kit::frame::series_style as shot_style;
use crate::report::kit::{Area, Backend, Drawn, Figure, Placement};

/// Width at which a figure is drawn for its PDF page, px; the drawing is then scaled to the text
/// width (880 units), so the page shows the PNG's layout with text at ≈ 0.77 of the PNG's size
/// (tick labels ≈ 7.8 pt) instead of cramming the panels into fewer units at full text size.
pub const PAGE_FIGURE_W: u32 = 1150;

/// A figure of the campaign report.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CampaignFigure {
    /// Aerodynamic terms against Mach number.
    Coefficients,
    /// α_t and its envelope against Mach number, all shots.
    Amplitude,
    /// Coefficient tables against α_t (only when a fit has one).
    Tables,
    /// The trims away from 0° against Mach number (only when a fit has one).
    Trims,
}

impl CampaignFigure {
    /// Every figure, in report order.
    pub const ALL: [CampaignFigure; 4] = [
        CampaignFigure::Coefficients,
        CampaignFigure::Amplitude,
        CampaignFigure::Tables,
        CampaignFigure::Trims,
    ];

    /// The figures of this report: the tables figure only when a fit has a table.
    pub fn present(d: &CampaignData) -> Vec<CampaignFigure> {
        CampaignFigure::ALL
            .into_iter()
            .filter(|f| *f != CampaignFigure::Tables || !tables::tabled(d).is_empty())
            .filter(|f| *f != CampaignFigure::Trims || !d.trims.is_empty())
            .collect()
    }
}

impl<'a> Figure<CampaignData<'a>> for CampaignFigure {
    /// File-name part.
    fn slug(&self) -> &'static str {
        match *self {
            CampaignFigure::Coefficients => "coefficients",
            CampaignFigure::Amplitude => "amplitude",
            CampaignFigure::Tables => "tables",
            CampaignFigure::Trims => "trims",
        }
    }

    /// Title.
    fn title(&self) -> &'static str {
        match *self {
            CampaignFigure::Coefficients => "Aerodynamic terms against Mach number",
            CampaignFigure::Amplitude => "Amplitude growth: \u{3b1}_t against Mach number",
            CampaignFigure::Tables => "Coefficient tables against \u{3b1}_t",
            CampaignFigure::Trims => "Trims against Mach number",
        }
    }

    /// PNG size, px.
    fn size_px(&self, d: &CampaignData) -> (u32, u32) {
        match *self {
            CampaignFigure::Coefficients => {
                let rows = d.terms.len().div_ceil(2).max(1) as u32;
                (1400, 200 + 330 * rows)
            }
            CampaignFigure::Amplitude => (1400, 1450),
            CampaignFigure::Tables => (1400, 200 + 560 * tables::tabled(d).len().max(1) as u32),
            CampaignFigure::Trims => (1400, 1300),
        }
    }

    /// Caption.
    fn caption(&self, d: &CampaignData) -> String {
        match *self {
            CampaignFigure::Coefficients => format!(
                "Each panel is one coefficient's α_t-power part, Σ_b c_(a,b)·(M − M_ref)^b, \
                 evaluated at the fit's mean Mach number (M_ref = {}), with the delta-method \
                 1σ from the term σ's and correlations (single fits: covariance scaled by their \
                 reduced χ²). Blue circles: single-shot fits ({} converged). Black squares: group \
                 (multiple) fits at the group's mean Mach, the horizontal bar spanning the group's \
                 Mach range ({} converged; hollow: explicit groups, filled: Mach-bin groups). \
                 Bars clipped at the panel edge end in a small arrowhead.",
                d.mach_ref_text(),
                d.singles(),
                d.groups()
            ),
            CampaignFigure::Amplitude => format!(
                "Top: the total angle of attack α_t of every converged shot against Mach number — \
                 points: the measured attitude with the fitted velocity; curves: the fitted flight. \
                 Bottom: the amplitude envelope, the per-cycle peaks of the fitted α_t. Each shot \
                 flies from right (high Mach) to left. {} shots. Grey: each group fit's \
                 point-estimate limit cycles with their delta-method ±1σ, dashed beyond its \
                 measured α_t; whether the data decide that a cycle exists, and below which \
                 amplitude, is the limit-cycle answer of the group's stability section.",
                d.shots.len()
            ),
            CampaignFigure::Trims => format!(
                "Every converged fit's statically stable trim away from 0\u{b0} inside the \
                 \u{3b1}_t its data covered, at the fit's mean Mach number: the zero \u{3b1}_eq of \
                 the fitted C_m, the slope C_m\u{3b1} and the damping C_mqs there, each with its \
                 delta-method \u{b1}1\u{3c3} over the fit's covariance, the trim's movement with \
                 the terms included ({} trims; database-trims.csv). Blue circles: single-shot \
                 fits; black squares: group fits at their mean Mach, the curve and band the \
                 group's trim followed over its Mach span.",
                d.trims.len()
            ),
            CampaignFigure::Tables => format!(
                "Each tabled coefficient against α_t at each fit's mean Mach number: the knots (points, \
                 ±1σ bars) and the interpolant (curve; for group fits with its delta-method ±1σ \
                 band from the knots' full covariance{}). Solid where the fit's stations reached, \
                 dashed beyond. Blue: single-shot fits; black: group fits.",
                match d.run.campaign.uncertainty {
                    crate::fit::result::group::Uncertainty::Total => ", total: with the shot-to-shot scatter",
                    crate::fit::result::group::Uncertainty::Statistical => "",
                }
            ),
        }
    }

    fn placement(&self) -> Placement {
        Placement::Scaled {
            canvas_w: PAGE_FIGURE_W,
        }
    }

    fn draw_content<DB: Backend>(&self, d: &CampaignData, area: &Area<DB>) -> Drawn {
        match *self {
            CampaignFigure::Coefficients => coefficients::coefficients(d, area, self.title()),
            CampaignFigure::Amplitude => amplitude::amplitude(d, area, self.title()),
            CampaignFigure::Tables => tables::tables(d, area, self.title()),
            CampaignFigure::Trims => trims::trims(d, area, self.title()),
        }
    }
}
