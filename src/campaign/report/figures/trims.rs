//! The trims against Mach number (issue 35): every converged fit's stable trim away from 0°
//! inside its data ([`crate::campaign::database::trims`]) — the trim angle, the slope `C_mα` and
//! the damping `C_mqs` there, each ±1σ (the trim's movement with the terms included) — for a
//! campaign of bodies that fly about a trim (fragments).

use super::super::data::CampaignData;
use crate::analysis::stability::trim::TrimQuantities;
use crate::campaign::database::{SourceKind, SourceTrim};
use crate::report::kit::axes::{extent, padded, panel, Area, Backend, Drawn};
use crate::report::kit::frame::{frame, Key};
use crate::report::kit::style::{self, fill, stroke};
use plotters::prelude::*;

/// A trim's panel quantity: (value, σ) in the panel's unit.
type Pick = fn(&TrimQuantities) -> (f64, Option<f64>);

/// The three panels: title, axis label and the quantity.
const PANELS: [(&str, &str, Pick); 3] = [
    ("trim angle \u{3b1}_eq", "\u{3b1}_eq (deg)", |t| {
        (
            t.alpha_eq.value.to_degrees(),
            t.alpha_eq.sigma.map(f64::to_degrees),
        )
    }),
    (
        "static slope at the trim C_m\u{3b1}(\u{3b1}_eq)",
        "C_m\u{3b1} (1/rad)",
        |t| (t.cm_alpha.value, t.cm_alpha.sigma),
    ),
    (
        "pitch damping at the trim C_mqs(\u{3b1}_eq)",
        "C_mqs",
        |t| (t.cmqs.value, t.cmqs.sigma),
    ),
];

pub(super) fn trims<DB: Backend>(d: &CampaignData, area: &Area<DB>, title: &str) -> Drawn {
    let keys = vec![
        (
            Key::PointOwnBar(style::FIT),
            "single-shot fit \u{b1}1\u{3c3}".to_string(),
        ),
        (
            Key::Group(false),
            "group fit \u{b1}1\u{3c3} at its mean Mach".to_string(),
        ),
        (
            Key::Band(style::SIGMA_BAND),
            "group fit over its Mach span \u{b1}1\u{3c3}".to_string(),
        ),
    ];
    let body = frame(area, title, &keys)?;
    let panels = body.split_evenly((PANELS.len(), 1));
    let xr = padded(
        extent(
            d.trims
                .iter()
                .flat_map(|t| t.mach_range)
                .chain(d.trims.iter().map(|t| t.mach)),
        ),
        0.04,
    );
    for ((name, label, pick), pa) in PANELS.iter().zip(&panels) {
        let pts: Vec<(&SourceTrim, f64, Option<f64>)> = d
            .trims
            .iter()
            .map(|t| {
                let (v, s) = pick(&t.at);
                (t, v, s)
            })
            .collect();
        let curves: Vec<Vec<(f64, f64, f64)>> = d
            .trims
            .iter()
            .map(|t| {
                t.curve
                    .iter()
                    .map(|(m, q)| {
                        let (v, s) = pick(q);
                        (*m, v, s.unwrap_or(0.0))
                    })
                    .collect()
            })
            .collect();
        let yr = padded(
            extent(
                pts.iter()
                    .flat_map(|&(_, v, s)| {
                        let s = s.unwrap_or(0.0);
                        [v - s, v + s]
                    })
                    .chain(
                        curves
                            .iter()
                            .flatten()
                            .flat_map(|&(_, v, s)| [v - s, v + s]),
                    ),
            ),
            0.1,
        );
        let mut chart = panel(pa, name, xr.clone(), yr, "Mach number M", label)?;
        for c in curves.iter().filter(|c| c.len() >= 2) {
            let mut band: Vec<(f64, f64)> = c.iter().map(|&(m, v, s)| (m, v + s)).collect();
            band.extend(c.iter().rev().map(|&(m, v, s)| (m, v - s)));
            chart.draw_series(std::iter::once(Polygon::new(band, fill(style::SIGMA_BAND))))?;
            chart.draw_series(LineSeries::new(
                c.iter().map(|&(m, v, _)| (m, v)),
                stroke(style::INK, 2),
            ))?;
        }
        for pass in [SourceKind::Single, SourceKind::Group] {
            for &(t, v, s) in pts.iter().filter(|p| p.0.kind == pass) {
                let group = pass == SourceKind::Group;
                let ink = if group { style::INK } else { style::FIT };
                if let Some(s) = s {
                    chart.draw_series(std::iter::once(PathElement::new(
                        vec![(t.mach, v - s), (t.mach, v + s)],
                        stroke(ink, if group { 2 } else { 1 }),
                    )))?;
                }
                if group {
                    let r = 6;
                    chart.draw_series(std::iter::once(
                        EmptyElement::at((t.mach, v))
                            + Rectangle::new([(-r, -r), (r, r)], fill(style::INK)),
                    ))?;
                } else {
                    chart.draw_series(std::iter::once(Circle::new(
                        (t.mach, v),
                        style::POINT_R,
                        fill(style::FIT),
                    )))?;
                }
            }
        }
    }
    Ok(())
}
