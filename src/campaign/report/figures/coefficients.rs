//! Aerodynamic terms against Mach number: each coefficient part of every converged fit.

use super::super::data::CampaignData;
use crate::campaign::database::SourceKind;
use crate::fit::result::group::Uncertainty;
use crate::physics::Coefficient;
use crate::report::kit::axes::{extent, padded, panel, Area, Backend, Drawn};
use crate::report::kit::format::superscript;
use crate::report::kit::frame::{frame, text_style, Key};
use crate::report::kit::style::{self, fill, stroke};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, VPos};

/// The caption of a coefficient part: its terms, e.g. `CAa0 + CAm1·(M − M_ref)`.
fn part_caption(d: &CampaignData, c: Coefficient, a: u32) -> String {
    let mut powers: Vec<u32> = d
        .sources
        .iter()
        .flat_map(|s| s.coefficients.iter())
        .filter(|t| t.coefficient == c && t.alpha_form.is_power() && t.alpha_power == a)
        .map(|t| t.mach_power)
        .collect();
    powers.sort();
    powers.dedup();
    let names: Vec<String> = powers
        .iter()
        .map(|&b| {
            let n = format!("{c}{}", crate::physics::aero::exponent_key(a, b));
            match b {
                0 => n,
                1 => format!("{n}\u{b7}(M \u{2212} M_ref)"),
                _ => format!("{n}\u{b7}(M \u{2212} M_ref){}", superscript(b)),
            }
        })
        .collect();
    format!(
        "{c} \u{3b1}_t{} part: {}",
        superscript(a),
        names.join(" + ")
    )
}

/// One fit's point on a coefficient-part panel.
struct PartPoint {
    mach: f64,
    span: [f64; 2],
    value: f64,
    sigma: Option<f64>,
    kind: SourceKind,
    explicit: bool,
}

pub(super) fn coefficients<DB: Backend>(d: &CampaignData, area: &Area<DB>, title: &str) -> Drawn {
    // A group's point is its random-effects value with the total σ unless the campaign asks for
    // the statistical one (the labels then are those of before the scatter existed).
    let total = match d.run.campaign.uncertainty {
        Uncertainty::Total => " (random effects, \u{b1}1\u{3c3} total)",
        Uncertainty::Statistical => "",
    };
    let keys = vec![
        (
            Key::PointOwnBar(style::FIT),
            "single-shot fit \u{b1}1\u{3c3}".to_string(),
        ),
        (Key::Group(true), format!("explicit group fit{total}")),
        (
            Key::Group(false),
            format!("Mach-bin group fit{total} (bar: its Mach span)"),
        ),
    ];
    let body = frame(area, title, &keys)?;
    if d.terms.is_empty() {
        body.draw(&Text::new(
            if d.sources.is_empty() {
                "no converged fit".to_string()
            } else {
                "no fit has \u{3b1}_t-power terms: the fits' terms are harmonics over the whole \
                 circle (their trims against Mach: the trims figure)"
                    .to_string()
            },
            (40, 40),
            text_style(style::LABEL_PX, &style::MUTED, HPos::Left, VPos::Top),
        ))?;
        return Ok(());
    }
    let rows = d.terms.len().div_ceil(2);
    let panels = body.split_evenly((rows, 2));
    let xr = padded(extent(d.sources.iter().flat_map(|s| s.mach_range)), 0.04);
    for (&(c, a), pa) in d.terms.iter().zip(&panels) {
        let pts = part_points(d, c, a);
        let yr = part_range(&pts);
        let mut chart = panel(
            pa,
            &part_caption(d, c, a),
            xr.clone(),
            yr.clone(),
            "Mach number M",
            &format!("{c} \u{3b1}_t{} part", superscript(a)),
        )?;
        // Singles first, groups on top.
        for pass in [SourceKind::Single, SourceKind::Group] {
            for p in pts.iter().filter(|p| p.kind == pass) {
                draw_point(&mut chart, p, &yr)?;
            }
        }
    }
    if let Some(free) = panels.get(d.terms.len()) {
        reading_note(free, d)?;
    }
    Ok(())
}

/// Each converged source's part `c`·α_t^`a` at its mean Mach, with its σ.
fn part_points(d: &CampaignData, c: Coefficient, a: u32) -> Vec<PartPoint> {
    d.sources
        .iter()
        .zip(&d.explicit)
        .filter_map(|(s, &explicit)| {
            let (value, sigma) = s.alpha_term_at(c, a, s.mean_mach)?;
            Some(PartPoint {
                mach: s.mean_mach,
                span: s.mach_range,
                value,
                sigma,
                kind: s.kind,
                explicit,
            })
        })
        .collect()
}

/// The panel's value range: every value and the groups' ±σ; single-shot bars only where they do
/// not swamp it.
fn part_range(pts: &[PartPoint]) -> std::ops::Range<f64> {
    let base = extent(pts.iter().flat_map(|p| {
        let s = if p.kind == SourceKind::Group {
            p.sigma.unwrap_or(0.0)
        } else {
            0.0
        };
        [p.value - s, p.value + s]
    }));
    let (blo, bhi) = base.unwrap_or((0.0, 1.0));
    let allow = 0.6 * (bhi - blo).max(1e-3 * blo.abs().max(bhi.abs())).max(1e-12);
    let full = extent(pts.iter().flat_map(|p| {
        let s = p.sigma.unwrap_or(0.0);
        [
            (p.value - s).max(blo - allow),
            (p.value + s).min(bhi + allow),
        ]
    }));
    padded(full, 0.08)
}

/// One source's point: a single fit's dot with its bar, or a group's square (open: explicit) with
/// its σ bar and its Mach span; a bar that runs off the panel ends in an arrowhead.
fn draw_point<DB: Backend>(
    chart: &mut crate::report::kit::axes::Chart<'_, DB>,
    p: &PartPoint,
    yr: &std::ops::Range<f64>,
) -> Drawn {
    let clip = |y: f64| y.clamp(yr.start, yr.end);
    let (m, span, v, sg, kind, ex) = (p.mach, p.span, p.value, p.sigma, p.kind, p.explicit);
    let group = kind == SourceKind::Group;
    let ink = if group { style::INK } else { style::FIT };
    if let Some(s) = sg {
        let (lo, hi) = (v - s, v + s);
        chart.draw_series(std::iter::once(PathElement::new(
            vec![(m, clip(lo)), (m, clip(hi))],
            stroke(ink, if group { 2 } else { 1 }),
        )))?;
        for (end, clipped, up) in [(hi, hi > yr.end, true), (lo, lo < yr.start, false)] {
            if clipped {
                chart.draw_series(std::iter::once(
                    EmptyElement::at((m, clip(end)))
                        + Polygon::new(
                            if up {
                                vec![(-5, 9), (5, 9), (0, 0)]
                            } else {
                                vec![(-5, -9), (5, -9), (0, 0)]
                            },
                            fill(ink),
                        ),
                ))?;
            }
        }
    }
    if group {
        chart.draw_series(std::iter::once(PathElement::new(
            vec![(span[0], v), (span[1], v)],
            stroke(style::INK, 2),
        )))?;
        for e in span {
            chart.draw_series(std::iter::once(
                EmptyElement::at((e, v))
                    + PathElement::new(vec![(0, -6), (0, 6)], stroke(style::INK, 2)),
            ))?;
        }
        let r = 6;
        let sq = [(-r, -r), (r, r)];
        if ex {
            chart.draw_series(std::iter::once(
                EmptyElement::at((m, v))
                    + Rectangle::new(sq, fill(style::PAPER))
                    + Rectangle::new(sq, stroke(style::INK, 2)),
            ))?;
        } else {
            chart.draw_series(std::iter::once(
                EmptyElement::at((m, v)) + Rectangle::new(sq, fill(style::INK)),
            ))?;
        }
    } else {
        chart.draw_series(std::iter::once(Circle::new(
            (m, v),
            style::POINT_R,
            fill(style::FIT),
        )))?;
    }
    Ok(())
}

/// The free cell (odd number of panels) says how to read the figure.
fn reading_note<DB: Backend>(free: &Area<DB>, d: &CampaignData) -> Drawn {
    let lines = [
        format!(
            "Each point: one fit's part at its mean Mach (M_ref = {}).",
            d.mach_ref_text()
        ),
        format!(
            "{} single-shot fits, {} group fits (converged).",
            d.singles(),
            d.groups()
        ),
        format!(
            "Group bars: 1\u{3c3} {}vertically, the group's Mach span horizontally.",
            match d.run.campaign.uncertainty {
                Uncertainty::Total => "total (with the shot-to-shot scatter) ",
                Uncertainty::Statistical => "",
            }
        ),
        "Arrowheads: a 1\u{3c3} bar that runs off the panel.".to_string(),
    ];
    for (i, l) in lines.iter().enumerate() {
        free.draw(&Text::new(
            l.clone(),
            (40, 70 + 34 * i as i32),
            text_style(style::TICK_PX, &style::MUTED, HPos::Left, VPos::Top),
        ))?;
    }
    Ok(())
}
