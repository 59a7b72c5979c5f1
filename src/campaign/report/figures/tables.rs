//! Coefficient tables against α_t (issue 18): each tabled coefficient's knots with their ±1σ and
//! the interpolant with its ±1σ band, of every converged fit that has the table, at the fit's mean
//! Mach number. Solid where the fit's data reached (its stations' α_t range), dashed beyond.

use super::super::data::CampaignData;
use crate::campaign::database::{FitSource, SourceKind};
use crate::physics::Coefficient;
use crate::report::kit::axes::{extent, padded, panel, Area, Backend, Drawn};
use crate::report::kit::frame::{frame, Key};
use crate::report::kit::style::{self, fill, stroke};
use plotters::prelude::*;

/// Points of an interpolant's curve and band over the α_t axis.
const CURVE_POINTS: usize = 121;

/// The tabled coefficients of the sources, in model order.
pub(super) fn tabled(d: &CampaignData) -> Vec<Coefficient> {
    let mut v: Vec<Coefficient> = d
        .sources
        .iter()
        .flat_map(|s| s.tables.iter().map(|t| t.coefficient))
        .collect();
    v.sort();
    v.dedup();
    v
}

/// One source's curve: (α_t deg, value, σ) along the axis, and its knots (α_t deg, value, σ).
type Curve = (Vec<(f64, f64, f64)>, Vec<(f64, f64, Option<f64>)>);

fn curve(s: &FitSource, c: Coefficient, x_max: f64) -> Option<Curve> {
    let grid = s.tables.iter().find(|t| t.coefficient == c)?;
    let fc = s.fitted();
    let line = (0..CURVE_POINTS)
        .map(|i| {
            let a = x_max * i as f64 / (CURVE_POINTS - 1) as f64;
            let e = fc.evaluate(c, a.to_radians(), s.mean_mach);
            (a, e.value, e.sigma.unwrap_or(0.0))
        })
        .collect();
    let knots = s
        .coefficients
        .iter()
        .filter(|k| k.coefficient == c && k.is_knot())
        .filter(|k| {
            k.mach.is_none_or(|m| {
                grid.mach.len() < 2 || (m - s.mean_mach).abs() < 0.5 * mach_step(&grid.mach)
            })
        })
        .map(|k| (k.alpha_deg.unwrap_or(0.0), k.value, k.sigma))
        .collect();
    Some((line, knots))
}

/// The smallest spacing of a Mach axis (its knots are drawn only near the fit's mean Mach).
fn mach_step(mach: &[f64]) -> f64 {
    mach.windows(2)
        .map(|w| w[1] - w[0])
        .fold(f64::INFINITY, f64::min)
}

pub(super) fn tables<DB: Backend>(d: &CampaignData, area: &Area<DB>, title: &str) -> Drawn {
    let keys = vec![
        (
            Key::PointOwnBar(style::FIT),
            "single-shot fit: knots \u{b1}1\u{3c3}, interpolant".to_string(),
        ),
        (
            Key::PointOwnBar(style::INK),
            "group fit: knots \u{b1}1\u{3c3}, interpolant".to_string(),
        ),
        (
            Key::Band(style::SIGMA_BAND),
            "group fit \u{b1}1\u{3c3} band".to_string(),
        ),
        (Key::Dashed(style::INK), "beyond the fit's data".to_string()),
    ];
    let body = frame(area, title, &keys)?;
    let coefs = tabled(d);
    let panels = body.split_evenly((coefs.len().max(1), 1));
    for (c, pa) in coefs.iter().zip(&panels) {
        let x_max = d
            .sources
            .iter()
            .filter_map(|s| s.tables.iter().find(|t| t.coefficient == *c))
            .filter_map(|g| g.alpha_deg.last().copied())
            .fold(0.0, f64::max);
        let curves: Vec<(&FitSource, Curve)> = d
            .sources
            .iter()
            .filter_map(|s| curve(s, *c, x_max).map(|cv| (s, cv)))
            .collect();
        // Range: the groups' bands and curves, and the knots each fit's data reached (single-shot
        // curves and σ bars beyond may run off the panel).
        let yr = padded(
            extent(curves.iter().flat_map(|(s, (line, knots))| {
                let group = s.kind == SourceKind::Group;
                let reach = s.alpha_t_range_deg[1];
                let band = line
                    .iter()
                    .filter(move |_| group)
                    .flat_map(|(_, v, sg)| [v - sg, v + sg]);
                let reached = knots
                    .iter()
                    .filter(move |k| group || k.0 <= reach)
                    .map(|k| k.1);
                band.chain(reached).collect::<Vec<_>>()
            })),
            0.08,
        );
        let mut chart = panel(
            pa,
            &format!("{c} table at each fit's mean Mach"),
            0.0..x_max,
            yr.clone(),
            "total angle of attack \u{3b1}_t (deg)",
            &c.to_string(),
        )?;
        let clip = |y: f64| y.clamp(yr.start, yr.end);
        for pass in [SourceKind::Single, SourceKind::Group] {
            for (s, (line, knots)) in curves.iter().filter(|(s, _)| s.kind == pass) {
                let group = pass == SourceKind::Group;
                let ink = if group { style::INK } else { style::FIT };
                if group {
                    let mut band: Vec<(f64, f64)> =
                        line.iter().map(|(a, v, sg)| (*a, clip(v + sg))).collect();
                    band.extend(line.iter().rev().map(|(a, v, sg)| (*a, clip(v - sg))));
                    chart.draw_series(std::iter::once(Polygon::new(
                        band,
                        fill(style::SIGMA_BAND),
                    )))?;
                }
                let reach = s.alpha_t_range_deg[1];
                let (inside, beyond): (Vec<_>, Vec<_>) = line
                    .iter()
                    .map(|(a, v, _)| (*a, clip(*v)))
                    .partition(|(a, _)| *a <= reach);
                let w = if group { style::CURVE_W } else { 1 };
                chart.draw_series(std::iter::once(PathElement::new(inside, stroke(ink, w))))?;
                chart.draw_series(DashedLineSeries::new(beyond, 8, 6, stroke(ink, w)))?;
                for (a, v, sg) in knots {
                    if let Some(sg) = sg {
                        chart.draw_series(std::iter::once(PathElement::new(
                            vec![(*a, clip(v - sg)), (*a, clip(v + sg))],
                            stroke(ink, if group { 2 } else { 1 }),
                        )))?;
                    }
                    chart.draw_series(std::iter::once(Circle::new(
                        (*a, *v),
                        style::POINT_R + u32::from(group),
                        fill(ink),
                    )))?;
                }
            }
        }
    }
    Ok(())
}
