//! Total angle of attack α_t vs distance and vs Mach, with the amplitude envelope.

use crate::report::data::ReportData;
use crate::report::kit::axes::{extent, padded, panel, Area, Backend, Drawn};
use crate::report::kit::frame::{frame, Key};
use crate::report::kit::style::{self, fill, stroke};
use plotters::prelude::*;

pub(super) fn alpha_t<DB: Backend>(d: &ReportData, area: &Area<DB>, title: &str) -> Drawn {
    let mut keys = vec![(Key::Line(style::FIT), "fitted \u{3b1}_t".to_string())];
    if !d.envelope.peaks.is_empty() {
        keys.push((
            Key::Triangle(style::ENVELOPE),
            "envelope: per-cycle peaks".to_string(),
        ));
    }
    if !d.envelope.troughs.is_empty() {
        keys.push((Key::Line(style::SECONDARY), "per-cycle minima".to_string()));
    }
    keys.push((
        Key::Point(style::MEASURED),
        "measured attitude, fitted velocity".to_string(),
    ));
    // The envelope predicted by the energy method, dA/ds = λ(A, M) A from the first fitted peak
    // (analysis::stability), drawn dashed over the fitted one.
    let predicted = crate::report::stability::predicted_envelope(d);
    if predicted.is_some() {
        keys.push((
            Key::Dashed(style::MEASURED),
            "predicted envelope (\u{3be})".to_string(),
        ));
    }
    let body = frame(area, title, &keys)?;
    let panels = body.split_evenly((2, 1));
    let deg = 1f64.to_degrees();
    let measured: Vec<(f64, f64, f64)> = d
        .stations
        .iter()
        .filter_map(|s| {
            let f = s.measured_flow?;
            Some((s.x_m, s.model.mach, f.alpha_t_rad * deg))
        })
        .collect();
    let y_hi = extent(
        d.dense
            .samples
            .iter()
            .map(|s| s.alpha_t_rad * deg)
            .chain(measured.iter().map(|m| m.2)),
    )
    .map_or(1.0, |e| e.1);
    let yr = 0.0..(y_hi * 1.08).max(0.1);
    for (k, a) in panels.iter().enumerate() {
        let along = |s: &crate::analysis::FlightSample| {
            if k == 0 {
                s.position_m[0]
            } else {
                s.mach
            }
        };
        let xr = padded(extent(d.dense.samples.iter().map(along)), 0.02);
        let (caption, xl) = if k == 0 {
            ("\u{3b1}_t vs distance", "downrange distance X (m)")
        } else {
            (
                "\u{3b1}_t vs Mach number (flight runs right to left)",
                "Mach number M",
            )
        };
        let mut chart = panel(a, caption, xr, yr.clone(), xl, "\u{3b1}_t (deg)")?;
        chart.draw_series(LineSeries::new(
            d.dense
                .samples
                .iter()
                .map(|s| (along(s), s.alpha_t_rad * deg)),
            stroke(style::FIT, style::CURVE_W),
        ))?;
        let ex = |e: &crate::analysis::envelope::Extremum| {
            (if k == 0 { e.x_m } else { e.mach }, e.alpha_t_rad * deg)
        };
        chart.draw_series(LineSeries::new(
            d.envelope.troughs.iter().map(ex),
            stroke(style::SECONDARY, 2),
        ))?;
        chart.draw_series(LineSeries::new(
            d.envelope.peaks.iter().map(ex),
            stroke(style::ENVELOPE, 3),
        ))?;
        chart.draw_series(
            d.envelope
                .peaks
                .iter()
                .map(|e| TriangleMarker::new(ex(e), 7, fill(style::ENVELOPE))),
        )?;
        if let Some(p) = &predicted {
            chart.draw_series(DashedLineSeries::new(
                p.iter()
                    .map(|&(x, m, a)| (if k == 0 { x } else { m }, a))
                    .filter(|q| q.1 <= yr.end),
                10,
                7,
                stroke(style::MEASURED, 2),
            ))?;
        }
        chart.draw_series(measured.iter().map(|&(x, m, a)| {
            Circle::new(
                (if k == 0 { x } else { m }, a),
                style::POINT_R,
                fill(style::MEASURED),
            )
        }))?;
    }
    Ok(())
}
