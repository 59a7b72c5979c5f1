//! Swerve: lateral and vertical position of the CG vs distance.

use super::{channel_vs_x, outlier_keys};
use crate::input::Channel;
use crate::report::data::ReportData;
use crate::report::kit::axes::{Area, Backend, Drawn};
use crate::report::kit::frame::{frame, note, Key};
use crate::report::kit::style::{self};

pub(super) fn swerve<DB: Backend>(d: &ReportData, area: &Area<DB>, title: &str) -> Drawn {
    let mut keys = vec![
        (Key::Line(style::FIT), "fitted".to_string()),
        (
            Key::PointBar(style::MEASURED),
            "measured \u{b1}1\u{3c3}".to_string(),
        ),
    ];
    keys.extend(outlier_keys(d, &[Channel::Y, Channel::Z]));
    let body = frame(area, title, &keys)?;
    let panels = body.split_evenly((2, 1));
    for (ch, a) in [Channel::Y, Channel::Z].into_iter().zip(&panels) {
        if !d.measured(ch) {
            note(a, if ch == Channel::Y { "Y" } else { "Z" }, "not measured")?;
            continue;
        }
        if ch == Channel::Y {
            channel_vs_x(
                d,
                a,
                ch,
                "Lateral Y (right looking downrange)",
                "Y (mm)",
                1e3,
                |s| s.position_m[1],
            )?;
        } else {
            channel_vs_x(d, a, ch, "Vertical Z (down)", "Z (mm)", 1e3, |s| {
                s.position_m[2]
            })?;
        }
    }
    Ok(())
}
