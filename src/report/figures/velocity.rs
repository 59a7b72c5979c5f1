//! Speed and Mach number vs distance, with finite-difference speeds from the stations.

use crate::input::Channel;
use crate::report::data::ReportData;
use crate::report::kit::axes::{extent, padded, panel, Area, Backend, Drawn};
use crate::report::kit::frame::{frame, note, Key};
use crate::report::kit::style::{self, fill, stroke};
use plotters::prelude::*;

/// A speed from consecutive stations with measured X: `Δs/Δt` measured and fitted.
#[derive(Debug, Clone, Copy)]
struct SpeedPoint {
    /// Midpoint X, m.
    x_m: f64,
    /// Measured Δs/Δt, m/s.
    measured: f64,
    /// Fitted Δs/Δt over the same interval, m/s.
    fitted: f64,
    /// 1σ of the measured value, m/s.
    sigma: f64,
}

/// Finite-difference speeds between consecutive stations with measured X (and Y, Z when both
/// stations have them); the σ is that of ΔX (the lateral terms enter at second order).
fn measured_speeds(d: &ReportData) -> Vec<SpeedPoint> {
    let mut out = Vec::new();
    for w in d.stations.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        let dt = b.obs.t_s - a.obs.t_s;
        let (Some(xa), Some(xb)) = (a.obs.get(Channel::X), b.obs.get(Channel::X)) else {
            continue;
        };
        if dt <= 0.0 {
            continue;
        }
        let mut ds2 = (xb - xa).powi(2);
        let mut dm2 = (b.model.position_m[0] - a.model.position_m[0]).powi(2);
        for c in [Channel::Y, Channel::Z] {
            if let (Some(p), Some(q)) = (a.obs.get(c), b.obs.get(c)) {
                ds2 += (q - p).powi(2);
                let i = c.index();
                dm2 += (b.model.position_m[i] - a.model.position_m[i]).powi(2);
            }
        }
        let var = a.obs.sigma[0].powi(2) + b.obs.sigma[0].powi(2);
        out.push(SpeedPoint {
            x_m: 0.5 * (xa + xb),
            measured: ds2.sqrt() / dt,
            fitted: dm2.sqrt() / dt,
            sigma: var.sqrt() / dt,
        });
    }
    out
}

pub(super) fn velocity<DB: Backend>(d: &ReportData, area: &Area<DB>, title: &str) -> Drawn {
    let meas = measured_speeds(d);
    let mut keys = vec![(Key::Line(style::FIT), "fitted".to_string())];
    if !meas.is_empty() {
        keys.push((
            Key::PointBar(style::MEASURED),
            "\u{394}s/\u{394}t of measured positions \u{b1}1\u{3c3}".to_string(),
        ));
    }
    let body = frame(area, title, &keys)?;
    let panels = body.split_evenly((3, 1));
    let xs = || d.dense.samples.iter().map(|s| s.position_m[0]);
    let xr = padded(extent(xs().chain(meas.iter().map(|m| m.x_m))), 0.02);
    let xl = "downrange distance X (m)";
    let vr = padded(
        extent(
            d.dense
                .samples
                .iter()
                .map(|s| s.speed_m_s)
                .chain(meas.iter().map(|m| m.measured)),
        ),
        0.06,
    );
    let mut chart = panel(&panels[0], "Air speed V", xr.clone(), vr, xl, "V (m/s)")?;
    chart.draw_series(LineSeries::new(
        d.dense
            .samples
            .iter()
            .map(|s| (s.position_m[0], s.speed_m_s)),
        stroke(style::FIT, style::CURVE_W),
    ))?;
    chart.draw_series(
        meas.iter()
            .map(|m| Circle::new((m.x_m, m.measured), style::POINT_R, fill(style::MEASURED))),
    )?;

    // Speed residual: what the drag fit has to explain, at the scale of the position noise.
    if meas.is_empty() {
        note(
            &panels[1],
            "Speed residual",
            "X not measured at consecutive stations",
        )?;
    } else {
        let half = meas
            .iter()
            .map(|m| (m.measured - m.fitted).abs() + m.sigma)
            .fold(0.0, f64::max)
            * 1.1;
        let half = half.max(1e-6);
        let mut chart = panel(
            &panels[1],
            "Speed residual: measured \u{2212} fitted \u{394}s/\u{394}t",
            xr.clone(),
            -half..half,
            xl,
            "\u{394}V (m/s)",
        )?;
        chart.draw_series(LineSeries::new(
            [(xr.start, 0.0), (xr.end, 0.0)],
            stroke(style::FIT, style::CURVE_W),
        ))?;
        chart.draw_series(meas.iter().map(|m| {
            let r = m.measured - m.fitted;
            ErrorBar::new_vertical(
                m.x_m,
                r - m.sigma,
                r,
                r + m.sigma,
                stroke(style::SIGMA_BAR, 1),
                8,
            )
        }))?;
        chart.draw_series(meas.iter().map(|m| {
            Circle::new(
                (m.x_m, m.measured - m.fitted),
                style::POINT_R,
                fill(style::MEASURED),
            )
        }))?;
    }

    let mr = padded(extent(d.dense.samples.iter().map(|s| s.mach)), 0.06);
    let mut chart = panel(&panels[2], "Mach number", xr, mr, xl, "M")?;
    chart.draw_series(LineSeries::new(
        d.dense.samples.iter().map(|s| (s.position_m[0], s.mach)),
        stroke(style::FIT, style::CURVE_W),
    ))?;
    Ok(())
}
