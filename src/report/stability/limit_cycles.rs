//! The limit-cycle amplitude vs Mach number (the LimitCycles figure): the point estimate's zeros
//! of ξ with their delta-method ±1σ band, and at each analysed Mach the sampled answer
//! ([`crate::analysis::stability::answer`]): a cycle's 5–95 % bar and median, the amplitudes above
//! which the question is undetermined (grey), the question's range (dotted), and the answers in
//! words.

use super::data::*;
use crate::analysis::stability::answer::{format_probability, Answer, LimitCycleAnswer};
use crate::report::kit::axes::{extent, padded, panel, Area, DrawError};
use crate::report::style::{self, fill, font, stroke};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// Fill of the undetermined amplitudes (a mid grey: visible over the delta-method band).
const UNDETERMINED: RGBColor = RGBColor(165, 165, 165);
/// Half-width of the answer marks at each analysed Mach, fraction of the Mach axis.
const ANSWER_BAR_HALF_WIDTH: f64 = 0.012;

/// The chart type the marks are drawn on.
type Chart<'a, DB> = ChartContext<
    'a,
    DB,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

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
        (
            tint(style::FIT),
            "point estimate \u{b1}1\u{3c3} (delta method)".to_string(),
            true,
        ),
        (style::INK, "sampled 5\u{2013}95 %".to_string(), false),
        (UNDETERMINED, "undetermined".to_string(), true),
    ];
    let body = strip(area, title, &keys)?;
    let machs: Vec<f64> = pts
        .iter()
        .map(|p| p.0)
        .chain(d.result.machs.iter().copied())
        .collect();
    let xr = padded(extent(machs), 0.03);
    let answers = &d.result.limit_cycles_answer;
    let yr = 0.0..extent(
        pts.iter()
            .map(|p| p.1 + p.2)
            .chain([d.source.amplitude_covered_deg()])
            .chain(answers.iter().map(|a| a.up_to_deg))
            .chain(answers.iter().flat_map(|a| a.cycles.iter().map(|c| c.p95))),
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
            (xr.start, d.source.amplitude_covered_deg()),
            (xr.end, d.source.amplitude_covered_deg()),
        ],
        6,
        6,
        stroke(style::MUTED, 1),
    ))?;
    chart.draw_series(std::iter::once(Text::new(
        if d.result.about.is_some() {
            "largest amplitude measured about the trim"
        } else {
            "largest measured \u{3b1}_t"
        },
        (
            xr.start + 0.01 * (xr.end - xr.start),
            d.source.amplitude_covered_deg(),
        ),
        font(style::NOTE_PX)
            .color(&style::MUTED)
            .pos(Pos::new(HPos::Left, VPos::Bottom)),
    )))?;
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
    answer_marks(&mut chart, answers, xr.clone())?;
    let words = answer_words(answers);
    if !words.is_empty() {
        chart.draw_series(std::iter::once(Text::new(
            words,
            (
                xr.start + 0.01 * (xr.end - xr.start),
                yr.end - 0.02 * (yr.end - yr.start),
            ),
            font(style::NOTE_PX)
                .color(&style::INK)
                .pos(Pos::new(HPos::Left, VPos::Top)),
        )))?;
    }
    Ok(())
}

/// The sampled answer at each analysed Mach: the undetermined amplitudes (grey, from the decided
/// amplitude to the question's), each cycle's 5–95 % bar with its median, and the question's
/// range (dotted).
fn answer_marks<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    answers: &[LimitCycleAnswer],
    xr: std::ops::Range<f64>,
) -> Result<(), DrawError>
where
    DB::ErrorType: 'static,
{
    let half = ANSWER_BAR_HALF_WIDTH * (xr.end - xr.start);
    for a in answers {
        if a.decided_up_to_deg < a.up_to_deg {
            chart.draw_series(std::iter::once(Rectangle::new(
                [
                    (a.mach - half, a.decided_up_to_deg),
                    (a.mach + half, a.up_to_deg),
                ],
                fill(UNDETERMINED),
            )))?;
        }
    }
    if let Some(top) = answers.first().map(|a| a.up_to_deg) {
        chart.draw_series(DashedLineSeries::new(
            [(xr.start, top), (xr.end, top)],
            2,
            5,
            stroke(style::INK, 1),
        ))?;
        chart.draw_series(std::iter::once(Text::new(
            format!("question: limit cycles below {top:.1}\u{b0}"),
            (xr.end - 0.01 * (xr.end - xr.start), top),
            font(style::NOTE_PX)
                .color(&style::INK)
                .pos(Pos::new(HPos::Right, VPos::Bottom)),
        )))?;
    }
    // A cycle's bar only where the answer is a cycle: for an undetermined answer the samples'
    // cycles are a minority's (their probability is in the JSON and the words).
    for a in answers.iter().filter(|a| a.answer == Answer::Cycle) {
        for c in &a.cycles {
            let col = if c.stable { style::FIT } else { style::FLAGGED };
            chart.draw_series(std::iter::once(PathElement::new(
                vec![(a.mach, c.p05), (a.mach, c.p95)],
                stroke(style::INK, 2),
            )))?;
            for y in [c.p05, c.p95] {
                chart.draw_series(std::iter::once(PathElement::new(
                    vec![(a.mach - 0.5 * half, y), (a.mach + 0.5 * half, y)],
                    stroke(style::INK, 2),
                )))?;
            }
            chart.draw_series(std::iter::once(Circle::new((a.mach, c.p50), 5, fill(col))))?;
        }
    }
    Ok(())
}

/// The answers in one line: the kinds with the Mach numbers that have them, e.g.
/// "below 19.0°: no limit cycle at M 1.55–2.77 (P(cycle) < 0.01)".
pub(crate) fn answer_words(answers: &[LimitCycleAnswer]) -> String {
    if answers.is_empty() {
        return String::new();
    }
    let kinds = [Answer::Cycle, Answer::Undetermined, Answer::None];
    let parts: Vec<String> = kinds
        .iter()
        .filter_map(|k| {
            let here: Vec<&LimitCycleAnswer> = answers.iter().filter(|a| a.answer == *k).collect();
            let (first, last) = (here.first()?, here.last()?);
            let ms = if here.len() == 1 {
                format!("M {:.2}", first.mach)
            } else {
                format!("M {:.2}\u{2013}{:.2}", first.mach, last.mach)
            };
            let pmax = here.iter().map(|a| a.p_cycle).fold(0.0, f64::max);
            let pmin = here.iter().map(|a| a.p_cycle).fold(1.0, f64::min);
            Some(match k {
                Answer::Cycle => format!(
                    "a limit cycle at {ms} (P {})",
                    format_probability(pmin).replace("= ", "\u{2265} ")
                ),
                Answer::None => format!(
                    "no limit cycle at {ms} (P(cycle) {})",
                    format_probability(pmax).replace("= ", "\u{2264} ")
                ),
                Answer::Undetermined => format!(
                    "undetermined at {ms} (above {:.1}\u{b0}; P(cycle) {:.2}\u{2013}{:.2})",
                    here.iter()
                        .map(|a| a.decided_up_to_deg)
                        .fold(f64::INFINITY, f64::min),
                    pmin,
                    pmax
                ),
            })
        })
        .collect();
    format!(
        "below {:.1}\u{b0}: {}",
        answers[0].up_to_deg,
        parts.join("; ")
    )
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
