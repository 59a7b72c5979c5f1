//! What the stability analysis adds to other figures: a shot's predicted amplitude envelope (on
//! the α_t figure) and the groups' limit cycles with the shots' predicted envelopes (on the
//! campaign amplitude-growth figure).

use super::data::*;
use super::limit_cycles::branches;
use crate::analysis::stability::result::StabilitySource;
use crate::report::data::ReportData;
use crate::report::kit::axes::{extent, DrawError};
use crate::report::style::{self, fill, font, stroke};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::RGBColor;

/// The envelope predicted by `dA/ds = λ(A, M(s)) A` along a shot's fitted flight from its first
/// fitted α_t peak: `(x_m, mach, amplitude_deg)` per dense sample (`None` without a peak, or for
/// a model over the whole circle, [`crate::fit::FitResult::is_whole_circle`]).
pub fn predicted_envelope(d: &ReportData) -> Option<Vec<(f64, f64, f64)>> {
    // The energy method is about α_t = 0; a body about a trim has no envelope from it (yet).
    if d.fit.is_whole_circle() {
        return None;
    }
    let first = d.envelope.peaks.first()?;
    let src = StabilitySource::of_fit(d.fit);
    Some(
        src.model
            .predicted_envelope_along(&d.dense.samples, first.t_s, first.alpha_t_rad)
            .into_iter()
            .map(|(x, m, a)| (x, m, a.to_degrees()))
            .collect(),
    )
}

/// A 2-D chart with f64 axes.
pub type Chart2d<'a, DB> = ChartContext<
    'a,
    DB,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// The stable limit cycles of a source on `n` Mach points over its Mach range:
/// `(mach, A* deg, σ deg, stable)`.
pub fn limit_cycle_points(src: &StabilitySource, n: usize) -> Vec<(f64, f64, f64, bool)> {
    let [lo, hi] = src.mach_range;
    let n = n.max(2);
    (0..n)
        .flat_map(|i| {
            let mach = lo + (hi - lo) * i as f64 / (n - 1) as f64;
            src.model.limit_cycles(mach).into_iter().map(move |lc| {
                (
                    mach,
                    lc.amplitude_rad.to_degrees(),
                    lc.sigma_rad.unwrap_or(0.0).to_degrees(),
                    lc.stable,
                )
            })
        })
        .collect()
}

/// Mach points over which [`limit_cycle_top_deg`] looks for the largest limit cycle.
const TOP_MACH_POINTS: usize = 21;

/// Largest limit-cycle amplitude + σ of the sources, deg (for the axis range), if any.
pub fn limit_cycle_top_deg(groups: &[StabilitySource]) -> Option<f64> {
    top_of(
        groups
            .iter()
            .flat_map(|g| limit_cycle_points(g, TOP_MACH_POINTS)),
    )
}

/// Largest amplitude + σ (at most 90°) of the stable limit cycles among `points`, deg.
fn top_of(points: impl IntoIterator<Item = (f64, f64, f64, bool)>) -> Option<f64> {
    extent(
        points
            .into_iter()
            .filter(|p| p.3)
            .map(|p| (p.1 + p.2).min(90.0)),
    )
    .map(|e| e.1)
}

/// What the campaign amplitude-growth overlay draws, computed once (it is drawn twice: PNG and
/// PDF page) and in parallel (each Mach point and each shot is independent, so the result does not
/// depend on the number of threads).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct AmplitudeOverlay {
    /// Per group: its stable limit cycles on [`LIMIT_CYCLE_MACH_POINTS`] Mach points,
    /// `(mach, A* deg, σ deg, stable)`.
    pub stable: Vec<Vec<(f64, f64, f64, bool)>>,
    /// Largest limit-cycle amplitude + σ of the groups, deg ([`limit_cycle_top_deg`]).
    pub top_deg: Option<f64>,
    /// Per shot: its predicted envelope ([`predicted_envelope`]).
    pub predicted: Vec<Option<Vec<(f64, f64, f64)>>>,
}

impl AmplitudeOverlay {
    /// The overlay of `groups` and `shots`.
    pub fn new(shots: &[ReportData], groups: &[StabilitySource]) -> Self {
        use rayon::prelude::*;
        // The Mach grid of the axis range is every `STRIDE`-th point of the drawn one (the same
        // f64 values: `(hi − lo)·kj/(k(n − 1))` and `(hi − lo)·j/(n − 1)` round alike, k = 4), so
        // the axis range is read from the drawn points instead of solved for again.
        const STRIDE: usize = (LIMIT_CYCLE_MACH_POINTS - 1) / (TOP_MACH_POINTS - 1);
        const _: () = assert!(STRIDE * (TOP_MACH_POINTS - 1) == LIMIT_CYCLE_MACH_POINTS - 1);
        let (per_mach, predicted): (Vec<Vec<Vec<LimitPoint>>>, _) = rayon::join(
            || {
                groups
                    .par_iter()
                    .map(|g| limit_cycles_per_mach(g, LIMIT_CYCLE_MACH_POINTS))
                    .collect()
            },
            || shots.par_iter().map(predicted_envelope).collect(),
        );
        let top_deg = top_of(per_mach.iter().flat_map(|g| {
            g.iter()
                .step_by(STRIDE)
                .flat_map(|points| points.iter().copied())
        }));
        let stable = per_mach
            .into_iter()
            .map(|g| g.into_iter().flatten().filter(|p| p.3).collect())
            .collect();
        AmplitudeOverlay {
            stable,
            top_deg,
            predicted,
        }
    }
}

/// A limit cycle as drawn: `(mach, A* deg, σ deg, stable)`.
type LimitPoint = (f64, f64, f64, bool);

/// The limit cycles of [`limit_cycle_points`], one list per Mach point, the Mach points solved in
/// parallel (same points, same order).
fn limit_cycles_per_mach(src: &StabilitySource, n: usize) -> Vec<Vec<LimitPoint>> {
    use rayon::prelude::*;
    let [lo, hi] = src.mach_range;
    let n = n.max(2);
    (0..n)
        .into_par_iter()
        .map(|i| {
            let mach = lo + (hi - lo) * i as f64 / (n - 1) as f64;
            src.model
                .limit_cycles(mach)
                .into_iter()
                .map(|lc| {
                    (
                        mach,
                        lc.amplitude_rad.to_degrees(),
                        lc.sigma_rad.unwrap_or(0.0).to_degrees(),
                        lc.stable,
                    )
                })
                .collect()
        })
        .collect()
}

/// The campaign amplitude-growth overlay (vs Mach): each group's stable limit-cycle amplitude with
/// a ±1σ band (dashed where extrapolated), and each shot's predicted envelope (dashed, in the
/// shot's colour from `colours`); `overlay` holds what is drawn ([`AmplitudeOverlay::new`] of
/// `groups` and the shots).
pub fn campaign_amplitude_overlay<DB: DrawingBackend>(
    chart: &mut Chart2d<'_, DB>,
    overlay: &AmplitudeOverlay,
    colours: &[RGBColor],
    groups: &[StabilitySource],
    y_max_deg: f64,
) -> Result<(), DrawError>
where
    DB::ErrorType: 'static,
{
    let stable = &overlay.stable;
    // All bands first, then every line and label on top of them.
    for pts in stable {
        for br in branches(pts) {
            let mut band: Vec<(f64, f64)> = br
                .iter()
                .map(|p| (p.0, (p.1 + p.2).min(y_max_deg)))
                .collect();
            band.extend(br.iter().rev().map(|p| (p.0, (p.1 - p.2).max(0.0))));
            chart.draw_series(std::iter::once(Polygon::new(
                band,
                fill(RGBColor(226, 226, 226)),
            )))?;
        }
    }
    // Labels: the group name above the middle of its line, moved up past any label already placed
    // (pixel boxes from the embedded font's advances), so neighbouring groups stay readable.
    let mut placed: Vec<(i32, i32, i32, i32)> = vec![];
    let label_h = (style::NOTE_PX * 1.25) as i32;
    for (g, pts) in groups.iter().zip(stable) {
        for br in branches(pts) {
            let line: Vec<(f64, f64)> = br.iter().map(|p| (p.0, p.1)).collect();
            if line.len() < 2 {
                continue;
            }
            let ext = br.iter().any(|p| g.extrapolated(p.1, p.0));
            if ext {
                chart.draw_series(DashedLineSeries::new(
                    line.clone(),
                    10,
                    7,
                    stroke(style::INK, 2),
                ))?;
            } else {
                chart.draw_series(LineSeries::new(line.clone(), stroke(style::INK, 2)))?;
            }
            let (m, a) = line[line.len() / 2];
            let text = g.name.clone();
            let w =
                crate::report::kit::text::text_width(&text, style::NOTE_PX, false).ceil() as i32;
            let (px, mut py) = chart.backend_coord(&(m, a));
            let mut bx = (px - w / 2, py - label_h, px + w / 2, py);
            while let Some(hit) = placed
                .iter()
                .find(|b| bx.0 < b.2 && b.0 < bx.2 && bx.1 < b.3 && b.1 < bx.3)
            {
                py = hit.1 - 1;
                bx = (bx.0, py - label_h, bx.2, py);
            }
            placed.push(bx);
            // Back to data coordinates for the chart's text element.
            let (x0, x1) = (chart.x_range().start, chart.x_range().end);
            let (y0, y1) = (chart.y_range().start, chart.y_range().end);
            let (p0, p1) = (
                chart.backend_coord(&(x0, y0)),
                chart.backend_coord(&(x1, y1)),
            );
            let y_data = y0 + (f64::from(py - p0.1) / f64::from(p1.1 - p0.1)) * (y1 - y0);
            chart.draw_series(std::iter::once(Text::new(
                text,
                (m, y_data),
                font(style::NOTE_PX)
                    .color(&style::INK)
                    .pos(Pos::new(HPos::Center, VPos::Bottom)),
            )))?;
        }
    }
    for (i, p) in overlay.predicted.iter().enumerate() {
        let Some(p) = p else {
            continue;
        };
        let c = colours.get(i).copied().unwrap_or(style::MEASURED);
        chart.draw_series(DashedLineSeries::new(
            p.iter()
                .map(|&(_, m, a)| (m, a))
                .filter(|q| q.1 <= y_max_deg),
            8,
            6,
            stroke(c, 1),
        ))?;
    }
    Ok(())
}
