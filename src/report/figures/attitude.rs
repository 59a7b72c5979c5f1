//! Attitude: measured Euler angles with their σ bars and the fitted trajectory, vs distance.

use super::{channel_vs_x, outlier_keys};
use crate::input::Channel;
use crate::report::data::ReportData;
use crate::report::kit::axes::{Area, Backend, Drawn};
use crate::report::kit::frame::{frame, Key};
use crate::report::kit::style::{self};

pub(super) fn attitude<DB: Backend>(d: &ReportData, area: &Area<DB>, title: &str) -> Drawn {
    let mut channels = vec![Channel::Pitch, Channel::Yaw];
    if d.measured(Channel::Roll) {
        channels.push(Channel::Roll);
    }
    let mut keys = vec![
        (Key::Line(style::FIT), "fitted".to_string()),
        (
            Key::PointBar(style::MEASURED),
            "measured \u{b1}1\u{3c3}".to_string(),
        ),
    ];
    keys.extend(outlier_keys(d, &channels));
    let body = frame(area, title, &keys)?;
    let panels = body.split_evenly((channels.len(), 1));
    for (ch, a) in channels.iter().zip(&panels) {
        let deg = 1f64.to_degrees();
        match ch {
            Channel::Pitch => {
                channel_vs_x(d, a, *ch, "Pitch \u{3b8}", "\u{3b8} (deg)", deg, |s| {
                    s.euler_rad.1
                })?
            }
            Channel::Yaw => channel_vs_x(d, a, *ch, "Yaw \u{3c8}", "\u{3c8} (deg)", deg, |s| {
                s.euler_rad.2
            })?,
            _ => channel_vs_x(d, a, *ch, "Roll \u{3c6}", "\u{3c6} (deg)", deg, |s| {
                s.euler_rad.0
            })?,
        }
    }
    Ok(())
}
