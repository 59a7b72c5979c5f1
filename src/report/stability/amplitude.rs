//! Effective damping and ξ vs oscillation amplitude, one curve per Mach number with its 1σ band
//! (the Damping and Xi figures).

use super::data::*;
use crate::analysis::stability::StabilityModel;
use crate::report::kit::axes::{extent, padded, panel, Area, Chart, DrawError};
use crate::report::style::{self, fill, font, stroke};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::RGBColor;

/// Effective damping (`xi = false`) or ξ (`xi = true`) vs amplitude, one curve per Mach.
pub(super) fn amplitude_figure<DB: DrawingBackend>(
    d: &StabilityData,
    area: &Area<DB>,
    title: &str,
    xi: bool,
) -> Result<(), DrawError>
where
    DB::ErrorType: 'static,
{
    let a_max = d.amplitude_max_deg();
    let curves = mach_curves(d, xi, a_max);
    let mut keys: Vec<(RGBColor, String, bool)> = curves
        .iter()
        .enumerate()
        .map(|(i, (mach, _))| (colour(i), format!("M = {mach:.2}"), false))
        .collect();
    let compare = !xi && d.compare_drawn().next().is_some();
    if compare {
        keys.push((style::MEASURED, "compared table".into(), true));
    }
    let body = strip(area, title, &keys)?;
    let mut ys: Vec<f64> = curves
        .iter()
        .flat_map(|(_, p)| p.iter().flat_map(|&(_, v, s)| [v - s, v + s]))
        .collect();
    if compare {
        ys.extend(d.compare_drawn().flat_map(|c| {
            let s = c.cmqs_sigma.unwrap_or(0.0);
            [c.cmqs - s, c.cmqs + s]
        }));
    }
    if xi {
        ys.push(0.0);
    }
    let yr = padded(extent(ys), 0.08);
    let y_label = if xi { "\u{3be}" } else { "C_mqs,eff" };
    let mut chart = panel(
        &body,
        "",
        0.0..a_max,
        yr.clone(),
        if d.result.about.is_some() {
            "oscillation amplitude A about the trim (deg)"
        } else {
            "oscillation amplitude A (deg)"
        },
        y_label,
    )?;
    for (i, (_, p)) in curves.iter().enumerate() {
        let mut band: Vec<(f64, f64)> = p.iter().map(|&(a, v, s)| (a, v + s)).collect();
        band.extend(p.iter().rev().map(|&(a, v, s)| (a, v - s)));
        chart.draw_series(std::iter::once(Polygon::new(band, fill(tint(colour(i))))))?;
    }
    chart.draw_series(LineSeries::new(
        [(0.0, 0.0), (a_max, 0.0)],
        stroke(style::INK, 1),
    ))?;
    for (i, (mach, p)) in curves.iter().enumerate() {
        let c = colour(i);
        let inside: Vec<(f64, f64)> = p
            .iter()
            .filter(|q| !d.source.extrapolated(q.0, *mach))
            .map(|q| (q.0, q.1))
            .collect();
        let outside: Vec<(f64, f64)> = p
            .iter()
            .filter(|q| {
                d.source.extrapolated(q.0, *mach) || q.0 >= d.source.amplitude_covered_deg()
            })
            .map(|q| (q.0, q.1))
            .collect();
        if outside.len() >= 2 {
            chart.draw_series(DashedLineSeries::new(
                outside,
                10,
                7,
                stroke(c, style::CURVE_W),
            ))?;
        }
        if inside.len() >= 2 {
            chart.draw_series(LineSeries::new(inside, stroke(c, style::CURVE_W + 1)))?;
        }
    }
    if let (true, Some(q)) = (xi, &d.result.limit_cycle_question) {
        // The question's range: the answer (limit-cycle figure) speaks of zeros left of it.
        if q.up_to_deg < a_max {
            chart.draw_series(DashedLineSeries::new(
                [(q.up_to_deg, yr.start), (q.up_to_deg, yr.end)],
                2,
                5,
                stroke(style::INK, 1),
            ))?;
        }
        chart.draw_series(std::iter::once(Text::new(
            format!("question: up to {:.1}\u{b0}", q.up_to_deg),
            (q.up_to_deg.min(a_max), yr.end),
            font(style::NOTE_PX)
                .color(&style::INK)
                .pos(Pos::new(HPos::Right, VPos::Top)),
        )))?;
    }
    if xi {
        draw_limit_cycles(&mut chart, d)?;
    }
    if compare {
        draw_compared(&mut chart, d)?;
    }
    Ok(())
}

/// The point estimate's limit cycles on ξ = 0, in their Mach's colour (filled: stable).
fn draw_limit_cycles<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    d: &StabilityData,
) -> Result<(), DrawError>
where
    DB::ErrorType: 'static,
{
    for lc in &d.result.limit_cycles {
        let Some(i) = d.result.machs.iter().position(|m| *m == lc.mach) else {
            continue;
        };
        let c = colour(i);
        let p = (lc.amplitude_deg, 0.0);
        if lc.stable {
            chart.draw_series(std::iter::once(Circle::new(p, 8, fill(c))))?;
        } else {
            chart.draw_series(std::iter::once(Circle::new(p, 8, stroke(c, 3))))?;
        }
    }
    Ok(())
}

/// The compared table's points with their σ bars, each in the colour of the nearest Mach.
fn draw_compared<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    d: &StabilityData,
) -> Result<(), DrawError>
where
    DB::ErrorType: 'static,
{
    for r in d.compare_drawn() {
        let i = d
            .result
            .machs
            .iter()
            .enumerate()
            .min_by(|a, b| (a.1 - r.mach).abs().total_cmp(&(b.1 - r.mach).abs()))
            .map_or(0, |(i, _)| i);
        let c = colour(i);
        if let Some(s) = r.cmqs_sigma {
            chart.draw_series(std::iter::once(PathElement::new(
                vec![(r.amplitude_deg, r.cmqs - s), (r.amplitude_deg, r.cmqs + s)],
                stroke(style::SIGMA_BAR, 2),
            )))?;
        }
        chart.draw_series(std::iter::once(
            EmptyElement::at((r.amplitude_deg, r.cmqs))
                + Rectangle::new([(-7, -7), (7, 7)], fill(c))
                + Rectangle::new([(-7, -7), (7, 7)], stroke(style::INK, 1)),
        ))?;
    }
    Ok(())
}

/// ξ (`xi`) or the effective damping at [`CURVE_POINTS`] amplitudes over `[0, a_max]` deg, with
/// its 1σ, at each Mach of the result.
fn mach_curves(d: &StabilityData, xi: bool, a_max: f64) -> Vec<MachCurve> {
    let m: &StabilityModel = &d.source.model;
    let grid: Vec<f64> = (0..CURVE_POINTS)
        .map(|i| a_max * i as f64 / (CURVE_POINTS - 1) as f64)
        .collect();
    d.result
        .machs
        .iter()
        .map(|&mach| {
            let pts = grid
                .iter()
                .map(|&a| {
                    let e = if xi {
                        m.xi(a.to_radians(), mach)
                    } else {
                        m.cmqs_planar(a.to_radians(), mach)
                    };
                    (a, e.value, e.sigma.unwrap_or(0.0))
                })
                .collect();
            (mach, pts)
        })
        .collect()
}
