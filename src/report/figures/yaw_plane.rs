//! The yaw-plane trace: α̃ against β̃ in the fixed plane (non-rolling frame: the body axis and the
//! horizontal, [`crate::analysis::fixed_plane_angles`]) on equal scales, so a spinning body shows
//! its epicyclic arms rather than its roll.

use crate::report::data::ReportData;
use crate::report::kit::axes::{extent, panel, Area, Backend, Drawn};
use crate::report::kit::frame::{frame, Key};
use crate::report::kit::style::{self, fill, stroke};
use plotters::prelude::*;

pub(super) fn yaw_plane<DB: Backend>(d: &ReportData, area: &Area<DB>, title: &str) -> Drawn {
    let keys = vec![
        (Key::Line(style::FIT), "fitted".to_string()),
        (
            Key::Point(style::MEASURED),
            "measured attitude, fitted velocity".to_string(),
        ),
        (Key::Ring(style::SECONDARY), "first station".to_string()),
    ];
    let body = frame(area, title, &keys)?;
    let deg = 1f64.to_degrees();
    let curve: Vec<(f64, f64)> = d
        .dense
        .samples
        .iter()
        .map(|s| (s.beta_fp_rad * deg, s.alpha_fp_rad * deg))
        .collect();
    let meas: Vec<(f64, f64)> = d
        .stations
        .iter()
        .filter_map(|s| s.measured_fixed_plane.map(|(a, b)| (b * deg, a * deg)))
        .collect();
    let ex = extent(curve.iter().chain(&meas).map(|p| p.0)).unwrap_or((-1.0, 1.0));
    let ey = extent(curve.iter().chain(&meas).map(|p| p.1)).unwrap_or((-1.0, 1.0));
    // Equal scales: the plotting rectangle is the area less the label areas and margins of `panel`.
    let (w, h) = body.dim_in_pixel();
    let pw = (w as f64 - 96.0 - 12.0 - 28.0).max(10.0);
    let ph = (h as f64 - 58.0 - 24.0 - 30.0).max(10.0);
    let k = ((ex.1 - ex.0) / pw).max((ey.1 - ey.0) / ph).max(1e-9) * 1.1;
    let (cx, cy) = (0.5 * (ex.0 + ex.1), 0.5 * (ey.0 + ey.1));
    let xr = (cx - 0.5 * k * pw)..(cx + 0.5 * k * pw);
    let yr = (cy - 0.5 * k * ph)..(cy + 0.5 * k * ph);
    let mut chart = panel(
        &body,
        "",
        xr,
        yr,
        "sideslip \u{3b2}, fixed plane (deg)",
        "angle of attack \u{3b1}, fixed plane (deg)",
    )?;
    chart.draw_series(LineSeries::new(curve, stroke(style::FIT, style::CURVE_W)))?;
    chart.draw_series(
        meas.iter()
            .map(|&p| Circle::new(p, style::POINT_R, fill(style::MEASURED))),
    )?;
    if let Some(s) = d.stations.first() {
        let p = (s.model.beta_fp_rad * deg, s.model.alpha_fp_rad * deg);
        chart.draw_series(std::iter::once(Circle::new(
            p,
            10,
            stroke(style::SECONDARY, 3),
        )))?;
    }
    Ok(())
}
