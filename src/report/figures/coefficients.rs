//! The aerodynamic coefficients vs α_t at the mean Mach number, with 1σ bands.

use crate::report::data::{CoefficientCurve, ReportData};
use crate::report::kit::axes::{extent, padded, panel, Area, Backend, Drawn};
use crate::report::kit::format::{coefficient_name, significant, Symbol};
use crate::report::kit::frame::{frame, note, text_style, Key};
use crate::report::kit::style::{self, fill, stroke};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, VPos};

pub(super) fn coefficients<DB: Backend>(d: &ReportData, area: &Area<DB>, title: &str) -> Drawn {
    let keys = vec![
        (
            Key::Line(style::FIT),
            "fitted, \u{3b1}_t range of the shot".to_string(),
        ),
        (Key::Dashed(style::FIT), "extrapolated".to_string()),
        (Key::Band(style::FIT_BAND), "\u{b1}1\u{3c3}".to_string()),
    ];
    let mut keys = keys;
    if whole_circle(d) {
        keys.push((
            Key::Band(style::SIGMA_BAND),
            "\u{3b1}_t range of the shot".to_string(),
        ));
    }
    let body = frame(area, title, &keys)?;
    let panels = body.split_evenly((2, 2));
    for (c, a) in d.curves.iter().zip(&panels) {
        coefficient_panel(d, c, a)?;
    }
    Ok(())
}

/// Whether the panels span the whole circle (0–180°: harmonic terms or a trim away from 0°).
fn whole_circle(d: &ReportData) -> bool {
    d.curves
        .first()
        .and_then(|c| c.alpha_t_deg.last())
        .is_some_and(|a| *a >= 180.0)
}

fn coefficient_panel<DB: Backend>(d: &ReportData, c: &CoefficientCurve, area: &Area<DB>) -> Drawn {
    let caption = &coefficient_name(c.coefficient, Symbol::Plain);
    if c.terms.is_empty() {
        return note(area, caption, "not in the model");
    }
    let a_max = c.alpha_t_deg.last().copied().unwrap_or(1.0);
    let yr = padded(
        extent(
            c.value
                .iter()
                .zip(&c.sigma)
                .flat_map(|(v, s)| [v - s, v + s]),
        ),
        0.15,
    );
    let mut chart = panel(
        area,
        caption,
        0.0..a_max,
        yr.clone(),
        "total angle of attack \u{3b1}_t (deg)",
        c.coefficient.key(),
    )?;
    if whole_circle(d) {
        // Over the whole circle the shot's α_t range is a narrow stretch: shade it.
        let [lo, hi] = d.alpha_t_covered_deg;
        chart.draw_series(std::iter::once(Rectangle::new(
            [(lo, yr.start), (hi, yr.end)],
            fill(style::SIGMA_BAND),
        )))?;
    }
    if c.any_free {
        let mut band: Vec<(f64, f64)> = c
            .alpha_t_deg
            .iter()
            .zip(c.value.iter().zip(&c.sigma))
            .map(|(&a, (v, s))| (a, v + s))
            .collect();
        band.extend(
            c.alpha_t_deg
                .iter()
                .zip(c.value.iter().zip(&c.sigma))
                .rev()
                .map(|(&a, (v, s))| (a, v - s)),
        );
        chart.draw_series(std::iter::once(Polygon::new(band, fill(style::FIT_BAND))))?;
    }
    let [lo, hi] = d.alpha_t_covered_deg;
    let pts: Vec<(f64, f64)> = c
        .alpha_t_deg
        .iter()
        .copied()
        .zip(c.value.iter().copied())
        .collect();
    let inside: Vec<(f64, f64)> = pts
        .iter()
        .copied()
        .filter(|p| p.0 >= lo && p.0 <= hi)
        .collect();
    let below: Vec<(f64, f64)> = pts.iter().copied().filter(|p| p.0 <= lo).collect();
    let above: Vec<(f64, f64)> = pts.iter().copied().filter(|p| p.0 >= hi).collect();
    for seg in [below, above] {
        if seg.len() >= 2 {
            chart.draw_series(DashedLineSeries::new(
                seg,
                10,
                7,
                stroke(style::FIT, style::CURVE_W),
            ))?;
        }
    }
    chart.draw_series(LineSeries::new(
        inside,
        stroke(style::FIT, style::CURVE_W + 1),
    ))?;
    draw_knots(d, c, &mut chart, &yr)?;
    if c.coefficient == crate::physics::Coefficient::Cm {
        draw_trims(d, &mut chart, &yr)?;
    }
    // The terms, in the upper-left corner of the plotting area.
    let mut note_text = format!("terms: {}", c.terms.join(", "));
    if !c.any_free {
        note_text.push_str(" (held)");
    }
    // In the left corner away from the curve's start.
    let start_high = c
        .value
        .first()
        .is_some_and(|v| *v > 0.5 * (yr.start + yr.end));
    let span = yr.end - yr.start;
    let (y, v) = if start_high {
        (yr.start + 0.03 * span, VPos::Bottom)
    } else {
        (yr.end - 0.03 * span, VPos::Top)
    };
    chart.draw_series(std::iter::once(Text::new(
        note_text,
        (a_max * 0.02, y),
        text_style(style::TICK_PX, &style::MUTED, HPos::Left, v),
    )))?;
    Ok(())
}

/// The trims of the fit (zeros of C_m in (0°, 180°), [`crate::fit::result::Trim`]) as vertical
/// lines across the panel, each labelled with α_eq ± σ and whether it is stable.
fn draw_trims<DB: Backend>(
    d: &ReportData,
    chart: &mut crate::report::kit::axes::Chart<DB>,
    yr: &std::ops::Range<f64>,
) -> Drawn {
    let span = yr.end - yr.start;
    for (i, t) in d.fit.trim.iter().enumerate() {
        let a = t.alpha_eq_deg;
        let color: &'static RGBColor = if t.stable {
            &style::SECONDARY
        } else {
            &style::FLAGGED
        };
        chart.draw_series(DashedLineSeries::new(
            vec![(a, yr.start), (a, yr.end)],
            6,
            5,
            stroke(*color, 1),
        ))?;
        let sigma = t.sigma_deg.map_or(String::new(), |s| {
            format!(" \u{b1} {}", significant(s, 2, "").trim_end())
        });
        let label = format!(
            "trim {a:.2}\u{b0}{sigma}\u{b0}, {}",
            if t.stable { "stable" } else { "unstable" }
        );
        let (h, x) = if a > 90.0 {
            (HPos::Right, a - 1.5)
        } else {
            (HPos::Left, a + 1.5)
        };
        chart.draw_series(std::iter::once(Text::new(
            label,
            (x, yr.start + (0.06 + 0.08 * i as f64) * span),
            text_style(style::TICK_PX, color, h, VPos::Bottom),
        )))?;
    }
    Ok(())
}

/// A table's knots (the slice nearest the shot's mean Mach) as points with their ±1σ bars, clipped
/// to the panel.
fn draw_knots<DB: Backend>(
    d: &ReportData,
    c: &CoefficientCurve,
    chart: &mut crate::report::kit::axes::Chart<DB>,
    yr: &std::ops::Range<f64>,
) -> Drawn {
    let Some(grid) = d.fit.tables.iter().find(|g| g.coefficient == c.coefficient) else {
        return Ok(());
    };
    let mean = 0.5 * (d.fit.mach_range[0] + d.fit.mach_range[1]);
    let slice = grid
        .mach
        .iter()
        .copied()
        .min_by(|a, b| (a - mean).abs().total_cmp(&(b - mean).abs()));
    let clip = |y: f64| y.clamp(yr.start, yr.end);
    for k in d
        .fit
        .coefficients
        .iter()
        .filter(|k| k.coefficient == c.coefficient && k.is_knot() && k.mach == slice)
    {
        let a = k.alpha_deg.unwrap_or(0.0);
        if let Some(s) = k.sigma {
            chart.draw_series(std::iter::once(PathElement::new(
                vec![(a, clip(k.value - s)), (a, clip(k.value + s))],
                stroke(style::FIT, 1),
            )))?;
        }
        chart.draw_series(std::iter::once(Circle::new(
            (a, clip(k.value)),
            style::POINT_R + 1,
            fill(style::FIT),
        )))?;
    }
    Ok(())
}
