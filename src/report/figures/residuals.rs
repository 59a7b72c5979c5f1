//! Residuals (measured − fitted) per channel vs station.

use super::outlier_marks;
use crate::input::Channel;
use crate::report::data;
use crate::report::data::ReportData;
use crate::report::kit::axes::{panel, Area, Backend, Drawn};
use crate::report::kit::format::significant;
use crate::report::kit::frame::{frame, note, Key};
use crate::report::kit::style::{self, fill, stroke};
use plotters::prelude::*;

pub(super) fn residuals<DB: Backend>(d: &ReportData, area: &Area<DB>, title: &str) -> Drawn {
    let st = &d.fit.stations;
    let mut keys = vec![
        (Key::Point(style::MEASURED), "residual".to_string()),
        (Key::Band(style::SIGMA_BAND), "\u{b1}1\u{3c3}".to_string()),
    ];
    if st.iter().any(|s| !s.flagged.is_empty()) {
        keys.push((Key::Ring(style::FLAGGED), "flagged outlier".to_string()));
    }
    if st.iter().any(|s| !s.rejected.is_empty()) || !d.fit.rejected.is_empty() {
        keys.push((
            Key::Cross(style::REJECTED),
            "rejected (not fitted)".to_string(),
        ));
    }
    let body = frame(area, title, &keys)?;
    let panels = body.split_evenly((3, 2));
    let order = [
        Channel::X,
        Channel::Pitch,
        Channel::Y,
        Channel::Yaw,
        Channel::Z,
        Channel::Roll,
    ];
    let rms = &d.fit.residual_rms;
    for (ch, a) in order.into_iter().zip(&panels) {
        let (name, unit, r) = match ch {
            Channel::X => ("X", "mm", rms.x_mm),
            Channel::Y => ("Y", "mm", rms.y_mm),
            Channel::Z => ("Z", "mm", rms.z_mm),
            Channel::Pitch => ("pitch \u{3b8}", "deg", rms.pitch_deg),
            Channel::Yaw => ("yaw \u{3c8}", "deg", rms.yaw_deg),
            Channel::Roll => ("roll \u{3c6}", "deg", rms.roll_deg),
        };
        let i = ch.index();
        let pts: Vec<(f64, f64, bool, bool)> = st
            .iter()
            .enumerate()
            .filter_map(|(k, s)| {
                let v = s.residual[i]?;
                let rej = data::channel_listed(&s.rejected, None, ch)
                    || data::channel_listed(&d.fit.rejected, Some(&s.station), ch);
                Some((
                    (k + 1) as f64,
                    v,
                    data::channel_listed(&s.flagged, None, ch),
                    rej,
                ))
            })
            .collect();
        if pts.is_empty() {
            note(a, name, "not measured")?;
            continue;
        }
        let caption = match r {
            Some(r) => format!("{name}: rms {}", significant(r, 3, unit)),
            None => name.to_string(),
        };
        let sig_max = st.iter().map(|s| s.sigma[i]).fold(0.0, f64::max);
        let r_max = pts.iter().map(|p| p.1.abs()).fold(0.0, f64::max);
        let half = (1.12 * r_max).max(2.0 * sig_max).max(1e-9);
        let n = st.len() as f64;
        let mut chart = panel(
            a,
            &caption,
            0.5..n + 0.5,
            -half..half,
            "station (downrange order)",
            &format!("residual ({unit})"),
        )?;
        let mut band: Vec<(f64, f64)> = Vec::with_capacity(4 * st.len());
        for (k, s) in st.iter().enumerate() {
            let x = (k + 1) as f64;
            band.push((x - 0.5, s.sigma[i]));
            band.push((x + 0.5, s.sigma[i]));
        }
        for (k, s) in st.iter().enumerate().rev() {
            let x = (k + 1) as f64;
            band.push((x + 0.5, -s.sigma[i]));
            band.push((x - 0.5, -s.sigma[i]));
        }
        chart.draw_series(std::iter::once(Polygon::new(band, fill(style::SIGMA_BAND))))?;
        chart.draw_series(LineSeries::new(
            [(0.5, 0.0), (n + 0.5, 0.0)],
            stroke(style::MUTED, 1),
        ))?;
        chart.draw_series(
            pts.iter()
                .map(|&(x, v, _, _)| Circle::new((x, v), style::POINT_R, fill(style::MEASURED))),
        )?;
        let marks: Vec<_> = pts.iter().map(|&(x, v, f, r)| ((x, v), f, r)).collect();
        outlier_marks(&mut chart, &marks)?;
    }
    Ok(())
}
