//! The stability figures (issue 13): effective damping vs amplitude per Mach with 1σ bands and
//! external comparison points, the dynamic-stability indicator ξ vs amplitude with its zero
//! crossings (limit cycles), and the limit-cycle amplitude vs Mach with a ±1σ band; plus the
//! predicted amplitude envelope of a shot for the α_t figure.
//!
//! Solid where the data reached (amplitude ≤ the largest measured α_t, Mach within the stations'
//! range), dashed beyond (extrapolation). Same palette and fonts as the shot report
//! ([`super::style`]).

use super::kit::axes::{Area, Backend, Drawn};
use super::kit::{Figure, Placement};
pub use data::{StabilityData, CURVE_POINTS, LIMIT_CYCLE_MACH_POINTS, MACH_COLOURS, SIZE_PX};

mod amplitude;
pub mod data;
mod limit_cycles;
pub mod output;
mod overlay;
use amplitude::amplitude_figure;
pub use limit_cycles::limit_cycle_curve;
use limit_cycles::limit_cycle_figure;
pub use output::{
    campaign_stability_sections, shot_stability_section, stability_section, write_stability,
    StabilityFiles,
};
pub use overlay::{
    campaign_amplitude_overlay, limit_cycle_points, limit_cycle_top_deg, predicted_envelope,
    AmplitudeOverlay,
};

/// The stability figures.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StabilityFigure {
    /// C_mqs,eff vs amplitude.
    Damping,
    /// ξ vs amplitude.
    Xi,
    /// Limit-cycle amplitude vs Mach.
    LimitCycles,
}

impl StabilityFigure {
    /// All, in report order.
    pub const ALL: [StabilityFigure; 3] = [
        StabilityFigure::Damping,
        StabilityFigure::Xi,
        StabilityFigure::LimitCycles,
    ];

    /// File-name part: `<id>-stability-<slug>.png`.
    pub fn slug(self) -> &'static str {
        match self {
            StabilityFigure::Damping => "damping",
            StabilityFigure::Xi => "xi",
            StabilityFigure::LimitCycles => "limit-cycles",
        }
    }

    /// Title.
    pub fn title(self) -> &'static str {
        match self {
            StabilityFigure::Damping => "Effective pitch damping vs oscillation amplitude",
            StabilityFigure::Xi => "Dynamic-stability indicator \u{3be} vs amplitude",
            StabilityFigure::LimitCycles => "Limit-cycle amplitude vs Mach number",
        }
    }

    /// Caption for a PDF page.
    pub fn caption(self, d: &StabilityData) -> String {
        let ext = match &d.result.about {
            Some(a) => format!(
                "Amplitudes are about the trim \u{3b1}_eq = {:.2}\u{b0} (M {:.3}; followed in \
                 Mach). Solid within the data (amplitude \u{2264} {:.1}\u{b0}, the largest \
                 both sides of the trim reach in the measured \u{3b1}_t {:.1}\u{2013}{:.1}\u{b0}; \
                 Mach {:.2}\u{2013}{:.2}), dashed beyond.",
                a.alpha_eq_deg,
                a.mach,
                d.source.amplitude_covered_deg(),
                d.source.alpha_t_range_deg[0],
                d.source.alpha_t_range_deg[1],
                d.source.mach_range[0],
                d.source.mach_range[1]
            ),
            None => format!(
                "Solid within the data (amplitude \u{2264} {:.1}\u{b0}, the largest measured \
                 \u{3b1}_t; Mach {:.2}\u{2013}{:.2}), dashed beyond.",
                d.source.amplitude_covered_deg(),
                d.source.mach_range[0],
                d.source.mach_range[1]
            ),
        };
        match self {
            StabilityFigure::Damping => format!(
                "Planar effective damping C_mqs,eff(A, M) = \u{27e8}C_mqs({}) \
                 cos\u{b2}\u{3c6}\u{27e9}/\u{27e8}cos\u{b2}\u{3c6}\u{27e9} of {} with its \
                 delta-method 1\u{3c3} band, one curve per Mach number; {}{}",
                if d.result.about.is_some() {
                    "\u{3b1}_eq + A sin\u{3c6}"
                } else {
                    "A|sin\u{3c6}|"
                },
                d.source.name,
                ext,
                compare_caption(d)
            ),
            StabilityFigure::Xi => format!(
                "\u{3be} = C_D \u{2212} C_L\u{3b1} + (mD\u{b2}/2I_y) C_mqs,eff, with 1\u{3c3} band: \
                 \u{3be} > 0 the amplitude grows (\u{3bb} = \u{3c1}S\u{3be}/4m = {:.3e} \u{3be} \
                 per m). Zero crossings are limit cycles: filled circle stable (\u{2202}\u{3be}/\
                 \u{2202}A < 0), open circle unstable; dotted: the limit-cycle question's range. {}",
                d.result.growth_factor_per_m, ext
            ),
            StabilityFigure::LimitCycles => format!(
                "Amplitudes A* with \u{3be}(A*, M) = 0 of the point estimate and their \
                 implicit-function \u{b1}1\u{3c3} band; blue stable, vermillion unstable. At each \
                 Mach analysed, the sampled answer: black bars the 5\u{2013}95 % of a cycle where \
                 the answer is a cycle, grey the amplitudes above which the number of cycles is \
                 undetermined; dotted the question's range; the answers in words at the top. {}",
                ext
            ),
        }
    }
}

/// The stability figures are figures of the presentation kit: PNG, PDF page and caption are
/// handled as for every other figure.
impl<'a> Figure<StabilityData<'a>> for StabilityFigure {
    fn slug(&self) -> &'static str {
        StabilityFigure::slug(*self)
    }
    fn title(&self) -> &'static str {
        StabilityFigure::title(*self)
    }
    fn caption(&self, d: &StabilityData<'a>) -> String {
        StabilityFigure::caption(*self, d)
    }
    fn size_px(&self, _: &StabilityData<'a>) -> (u32, u32) {
        SIZE_PX
    }
    fn placement(&self) -> Placement {
        Placement::Direct { keep_aspect: true }
    }
    fn draw_content<DB: Backend>(&self, d: &StabilityData<'a>, area: &Area<DB>) -> Drawn {
        let title = StabilityFigure::title(*self);
        match self {
            StabilityFigure::Damping => amplitude_figure(d, area, title, false),
            StabilityFigure::Xi => amplitude_figure(d, area, title, true),
            StabilityFigure::LimitCycles => limit_cycle_figure(d, area, title),
        }
    }
}

/// The damping caption's sentence on the compared table: what is drawn and what is left out.
fn compare_caption(d: &StabilityData) -> String {
    if d.compare.is_empty() {
        return String::new();
    }
    let drawn = d.compare_drawn().count();
    let left = d.compare.len() - drawn;
    let mut s = format!(
        " Squares: the compared table (forced oscillation / CFD) at the Mach numbers the fit \
         covers, coloured by the nearest Mach curve ({drawn} of {} rows)",
        d.compare.len()
    );
    if left > 0 {
        let mut machs: Vec<f64> = d
            .compare
            .iter()
            .filter(|c| !d.source.covers_mach(c.mach))
            .map(|c| c.mach)
            .collect();
        machs.sort_by(f64::total_cmp);
        machs.dedup();
        let list: Vec<String> = machs.iter().map(|m| format!("{m}")).collect();
        s.push_str(&format!(
            "; {left} rows at Mach {} lie outside the fit's Mach range and are not drawn",
            list.join(", ")
        ));
    }
    s.push('.');
    s
}
