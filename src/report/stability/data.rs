//! What every stability figure draws and the pieces they share: the data, the Mach colours, the
//! title-and-key strip.

use crate::analysis::stability::compare::CompareRow;
use crate::analysis::stability::result::StabilitySource;
use crate::analysis::stability::StabilityResult;
use crate::report::kit::axes::{Area, DrawError};
use crate::report::style::{self, bold, fill, font, stroke};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::RGBColor;

/// Curve colours, one per Mach number (Okabe–Ito order, then repeated).
pub const MACH_COLOURS: [RGBColor; 7] = [
    style::FIT,
    style::ENVELOPE,
    style::SECONDARY,
    style::FLAGGED,
    style::REJECTED,
    RGBColor(86, 180, 233),
    style::MEASURED,
];
/// Points per curve.
pub const CURVE_POINTS: usize = 181;
/// Mach points of the limit-cycle curve.
pub const LIMIT_CYCLE_MACH_POINTS: usize = 81;
/// PNG size, px.
pub const SIZE_PX: (u32, u32) = (1200, 800);

/// A band colour: `c` mixed 20 % with white (opaque, see [`super::style`]).
pub(super) fn tint(c: RGBColor) -> RGBColor {
    let m = |v: u8| (255.0 + (f64::from(v) - 255.0) * 0.2).round() as u8;
    RGBColor(m(c.0), m(c.1), m(c.2))
}

pub(super) fn colour(i: usize) -> RGBColor {
    MACH_COLOURS[i % MACH_COLOURS.len()]
}

/// What the stability figures draw.
#[derive(Debug, Clone)]
pub struct StabilityData<'a> {
    /// The fit seen by the analysis.
    pub source: &'a StabilitySource,
    /// The tabulated result.
    pub result: &'a StabilityResult,
    /// A compared table (may be empty).
    pub compare: &'a [CompareRow],
}

impl StabilityData<'_> {
    /// The compared table's rows the figures draw: those at a Mach number the fit covers (the
    /// others are listed in the JSON and the text, without a z-score, but not drawn: a curve at
    /// one Mach number says nothing of a point at another).
    pub fn compare_drawn(&self) -> impl Iterator<Item = &CompareRow> {
        self.compare
            .iter()
            .filter(|c| self.source.covers_mach(c.mach))
    }

    /// Largest amplitude drawn, deg: beyond the table, the limit cycles and the compared points.
    pub fn amplitude_max_deg(&self) -> f64 {
        let m = self
            .result
            .amplitudes_deg
            .iter()
            .copied()
            .chain(self.result.limit_cycles.iter().map(|l| l.amplitude_deg))
            .chain(self.compare_drawn().map(|c| c.amplitude_deg))
            .chain([self.source.amplitude_covered_deg()])
            .fold(5.0, f64::max);
        (m * 1.15).min(90.0)
    }
}

/// A one-row legend under the title; returns the area below.
pub(super) fn strip<DB: DrawingBackend>(
    area: &Area<DB>,
    title: &str,
    keys: &[(RGBColor, String, bool)],
) -> Result<Area<DB>, DrawError> {
    area.draw(&Text::new(
        title.to_string(),
        (18, 12),
        bold(style::TITLE_PX)
            .color(&style::INK)
            .pos(Pos::new(HPos::Left, VPos::Top)),
    ))?;
    let (w, _) = area.dim_in_pixel();
    let lf: TextStyle = font(style::TICK_PX).into();
    let (mut x, mut y) = (18i32, 66i32);
    for (c, label, square) in keys {
        let (tw, _) = area.estimate_text_size(label, &lf)?;
        let wd = 44 + tw as i32 + 24;
        if x + wd > w as i32 - 18 && x > 18 {
            x = 18;
            y += 30;
        }
        if *square {
            area.draw(&Rectangle::new(
                [(x + 12, y - 6), (x + 24, y + 6)],
                fill(*c),
            ))?;
        } else {
            area.draw(&PathElement::new(
                vec![(x, y), (x + 36, y)],
                stroke(*c, style::CURVE_W + 1),
            ))?;
        }
        area.draw(&Text::new(
            label.clone(),
            (x + 44, y),
            font(style::TICK_PX)
                .color(&style::INK)
                .pos(Pos::new(HPos::Left, VPos::Center)),
        ))?;
        x += wd;
    }
    Ok(area.split_vertically(y + 22).1)
}

/// One Mach number's curve: `(mach, [(amplitude deg, value, σ)])`.
pub(super) type MachCurve = (f64, Vec<(f64, f64, f64)>);
