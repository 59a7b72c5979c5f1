//! The limit-cycle amplitude vs Mach number with its ±1σ band (the LimitCycles figure).

use super::data::*;
use crate::report::kit::axes::{extent, padded, panel, Area, DrawError};
use crate::report::style::{self, fill, font, stroke};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// The limit-cycle branches on a fine Mach grid over the analysed span: `(mach, A*, σ, stable)`
/// per root, in Mach order.
pub fn limit_cycle_curve(d: &StabilityData) -> Vec<(f64, f64, f64, bool)> {
    let (lo, hi) = d
        .result
        .machs
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &m| {
            (l.min(m), h.max(m))
        });
    let (lo, hi) = if lo.is_finite() && hi > lo {
        (lo, hi)
    } else {
        (
            d.source.mach_range[0],
            d.source.mach_range[1].max(d.source.mach_range[0] + 1e-3),
        )
    };
    let mut out = vec![];
    for i in 0..LIMIT_CYCLE_MACH_POINTS {
        let mach = lo + (hi - lo) * i as f64 / (LIMIT_CYCLE_MACH_POINTS - 1) as f64;
        for lc in d.source.model.limit_cycles(mach) {
            out.push((
                mach,
                lc.amplitude_rad.to_degrees(),
                lc.sigma_rad.unwrap_or(0.0).to_degrees(),
                lc.stable,
            ));
        }
    }
    out
}

pub(super) fn limit_cycle_figure<DB: DrawingBackend>(
    d: &StabilityData,
    area: &Area<DB>,
    title: &str,
) -> Result<(), DrawError>
where
    DB::ErrorType: 'static,
{
    let pts = limit_cycle_curve(d);
    let keys = vec![
        (style::FIT, "stable limit cycle".to_string(), false),
        (style::FLAGGED, "unstable limit cycle".to_string(), false),
        (tint(style::FIT), "\u{b1}1\u{3c3}".to_string(), true),
    ];
    let body = strip(area, title, &keys)?;
    let machs: Vec<f64> = pts
        .iter()
        .map(|p| p.0)
        .chain(d.result.machs.iter().copied())
        .collect();
    let xr = padded(extent(machs), 0.03);
    let yr = 0.0..extent(
        pts.iter()
            .map(|p| p.1 + p.2)
            .chain([d.source.alpha_t_range_deg[1]]),
    )
    .map_or(10.0, |e| (e.1 * 1.1).min(95.0));
    let mut chart = panel(
        &body,
        "",
        xr.clone(),
        yr.clone(),
        "Mach number M",
        "limit-cycle amplitude A* (deg)",
    )?;
    // The measured α_t ceiling: above it the cycles are extrapolated.
    chart.draw_series(DashedLineSeries::new(
        [
            (xr.start, d.source.alpha_t_range_deg[1]),
            (xr.end, d.source.alpha_t_range_deg[1]),
        ],
        6,
        6,
        stroke(style::MUTED, 1),
    ))?;
    chart.draw_series(std::iter::once(Text::new(
        "largest measured \u{3b1}_t",
        (
            xr.start + 0.01 * (xr.end - xr.start),
            d.source.alpha_t_range_deg[1],
        ),
        font(style::NOTE_PX)
            .color(&style::MUTED)
            .pos(Pos::new(HPos::Left, VPos::Bottom)),
    )))?;
    if pts.is_empty() {
        chart.draw_series(std::iter::once(Text::new(
            "no limit cycle in (0, 90\u{b0}) over this Mach range",
            (0.5 * (xr.start + xr.end), 0.5 * (yr.start + yr.end)),
            font(style::LABEL_PX)
                .color(&style::MUTED)
                .pos(Pos::new(HPos::Center, VPos::Center)),
        )))?;
        return Ok(());
    }
    for br in branches(&pts) {
        let c = if br[0].3 { style::FIT } else { style::FLAGGED };
        let mut band: Vec<(f64, f64)> = br.iter().map(|p| (p.0, p.1 + p.2)).collect();
        band.extend(br.iter().rev().map(|p| (p.0, p.1 - p.2)));
        chart.draw_series(std::iter::once(Polygon::new(band, fill(tint(c)))))?;
    }
    for br in branches(&pts) {
        let c = if br[0].3 { style::FIT } else { style::FLAGGED };
        if br.len() == 1 {
            chart.draw_series(std::iter::once(Circle::new((br[0].0, br[0].1), 5, fill(c))))?;
            continue;
        }
        for w in br.windows(2) {
            let seg = vec![(w[0].0, w[0].1), (w[1].0, w[1].1)];
            if d.source.extrapolated(w[0].1, w[0].0) || d.source.extrapolated(w[1].1, w[1].0) {
                chart.draw_series(DashedLineSeries::new(
                    seg,
                    10,
                    7,
                    stroke(c, style::CURVE_W + 1),
                ))?;
            } else {
                chart.draw_series(LineSeries::new(seg, stroke(c, style::CURVE_W + 1)))?;
            }
        }
    }
    for lc in &d.result.limit_cycles {
        let c = if lc.stable {
            style::FIT
        } else {
            style::FLAGGED
        };
        let s = lc.sigma_deg.unwrap_or(0.0);
        chart.draw_series(std::iter::once(PathElement::new(
            vec![
                (lc.mach, lc.amplitude_deg - s),
                (lc.mach, lc.amplitude_deg + s),
            ],
            stroke(c, 2),
        )))?;
    }
    Ok(())
}

/// Split limit-cycle points (Mach order) into branches: the j-th root of consecutive Mach points
/// with the same number of roots and the same stability continue branch j.
pub(crate) fn branches(pts: &[(f64, f64, f64, bool)]) -> Vec<Vec<(f64, f64, f64, bool)>> {
    let mut by_mach: Vec<Vec<(f64, f64, f64, bool)>> = vec![];
    for p in pts {
        match by_mach.last_mut() {
            Some(v) if v[0].0 == p.0 => v.push(*p),
            _ => by_mach.push(vec![*p]),
        }
    }
    let mut done: Vec<Vec<(f64, f64, f64, bool)>> = vec![];
    let mut open: Vec<Vec<(f64, f64, f64, bool)>> = vec![];
    for roots in by_mach {
        let same = open.len() == roots.len()
            && open
                .iter()
                .zip(&roots)
                .all(|(b, r)| b.last().is_some_and(|l| l.3 == r.3));
        if same {
            for (b, r) in open.iter_mut().zip(roots) {
                b.push(r);
            }
        } else {
            done.append(&mut open);
            open = roots.into_iter().map(|r| vec![r]).collect();
        }
    }
    done.append(&mut open);
    done
}
