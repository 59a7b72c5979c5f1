//! The flight's figures and PDF ([`crate::flight`]): α_t along the entry against Mach number with
//! the energy-method envelope, its delta-method band, the sampled flights' band and the range shots
//! the aerodynamics came from; the altitude–velocity path with the dynamic pressure; and
//! `flight.pdf` with the answer, the warnings, the figures and the similitude table.
//!
//! Both figures run with the flight, left to right: Mach number and speed fall to the right, so
//! the entry is at the left and the stop at the right. Everything is drawn from what the result
//! holds; a missing piece (no peaks, no envelope, no samples, no trajectory, non-finite values) is
//! left out and named in the figure and its caption, never a panic.

use super::kit::axes::{
    extent, padded, panel, panel_frame, panel_mesh, tick_formatter, Area, Backend, ChartOver,
    DrawError, Drawn,
};
use super::kit::document::{BODY, MARGIN_X, SMALL};
use super::kit::frame::{frame, note, text_style, Key};
use super::kit::style::{self, fill, stroke};
use super::kit::{figure_page, pdf, Align, Cell, Column, Document, Figure, Placement};
use crate::flight::similitude::{Similarity, SimilitudeRow, MATCH_FACTOR, REYNOLDS_FACTOR};
use crate::flight::{FlightResult, TrajectoryPoint};
use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint, Ranged};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, VPos};
use std::ops::Range;
use std::path::{Path, PathBuf};

/// PNG size of the α_t figure with its zoom panel, px.
const ALPHA_SIZE_PX: (u32, u32) = (1200, 1250);
/// PNG size of the α_t figure as one panel, px.
const ALPHA_SINGLE_SIZE_PX: (u32, u32) = (1200, 860);
/// PNG size of the altitude–velocity figure, px.
const PATH_SIZE_PX: (u32, u32) = (1200, 1100);

/// The 6-DoF α_t trace: [`style::FIT`] mixed 40 % with white (opaque), light enough that the
/// envelope and the bands read over its oscillation.
const TRACE: RGBColor = RGBColor(153, 199, 224);
/// The delta-method band of the envelope: [`style::ENVELOPE`] mixed 30 % with white.
const DELTA_BAND: RGBColor = RGBColor(248, 226, 179);
/// The range data's Mach interval (pale blue-grey, behind everything).
const DATA_SHADE: RGBColor = RGBColor(232, 240, 246);
/// The range shots' Mach × α_t boxes (grey: measurement).
const SHOT_FILL: RGBColor = RGBColor(214, 214, 214);
/// The sampled flights' band (median and 5–95 %).
const SAMPLED: RGBColor = style::SECONDARY;

/// A log Mach axis is used when the flight's Mach numbers span more than this factor: an entry
/// (Mach ~30 → 1.5, a factor 20) on a linear axis squeezes the last factor 2 — where the range
/// data are and where the amplitude is asked — into a twentieth of the width.
const LOG_SPAN: f64 = 4.0;
/// A zoom panel from the data's Mach interval to the stop is drawn when it spans less than this
/// fraction of the whole entry's (log) Mach axis.
const ZOOM_FRACTION: f64 = 0.5;
/// The zoom starts this factor above the data's (or the range shots') highest Mach number, to
/// show the approach into the data.
const ZOOM_ABOVE: f64 = 1.4;
/// Pixel columns the α_t trace is reduced to (its min and max in each): the full trace (every
/// accepted step, ~10⁴ points) looks the same and the PDF page stays small.
const TRACE_BUCKETS: usize = 1100;
/// Fraction of the panel's width the held part (left of the data's Mach interval) needs for its
/// label "← coefficients held at their M … values" (≈ 40 characters at the note size on the
/// 1200-px figure); a narrower one has the label right of the data's edge.
const HELD_LABEL_ROOM: f64 = 0.3;

/// The α_t figure's x label.
const X_LABEL: &str = "Mach number (flight \u{2192})";

/// Headroom above the highest value drawn, for the labels at the top of the α_t panels.
const HEADROOM: f64 = 1.22;

// ---------------------------------------------------------------------------------------------
// A reversed axis (the flight runs left to right), linear or logarithmic.

/// An axis with its larger values at the left, linear or logarithmic: Mach number and speed fall
/// as the vehicle flies, so the entry is at the left and the stop at the right.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Reversed {
    /// Smallest value (right end).
    lo: f64,
    /// Largest value (left end).
    hi: f64,
    /// Logarithmic.
    log: bool,
}

impl Reversed {
    /// The axis over `[lo, hi]` widened by `left` (above `hi`) and `right` (below `lo`) fractions
    /// of its length; a log axis needs `lo > 0`, and a bad range becomes `[0, 1]`.
    fn padded(lo: f64, hi: f64, log: bool, left: f64, right: f64) -> Self {
        let log = log && lo > 0.0;
        let (lo, hi) = if lo.is_finite() && hi.is_finite() && hi > lo {
            (lo, hi)
        } else if lo.is_finite() && lo == hi {
            let h = (lo.abs() * 0.05).max(1e-6);
            (
                if log { lo / 1.05 } else { lo - h },
                if log { lo * 1.05 } else { lo + h },
            )
        } else {
            return Reversed {
                lo: 0.0,
                hi: 1.0,
                log: false,
            };
        };
        let t = |v: f64| if log { v.ln() } else { v };
        let inv = |v: f64| if log { v.exp() } else { v };
        let span = t(hi) - t(lo);
        Reversed {
            lo: inv(t(lo) - right * span),
            hi: inv(t(hi) + left * span),
            log,
        }
    }

    fn t(&self, v: f64) -> f64 {
        if self.log {
            v.ln()
        } else {
            v
        }
    }

    fn inv(&self, t: f64) -> f64 {
        if self.log {
            t.exp()
        } else {
            t
        }
    }

    /// Fraction of the axis length from the left end (0) to `v`.
    fn frac(&self, v: f64) -> f64 {
        (self.t(self.hi) - self.t(v)) / (self.t(self.hi) - self.t(self.lo))
    }

    /// The value at fraction `f` of the length from the left end.
    fn at(&self, f: f64) -> f64 {
        self.inv(self.t(self.hi) - f * (self.t(self.hi) - self.t(self.lo)))
    }

    /// The value `df` of the axis length to the right of `v`.
    fn shifted(&self, v: f64, df: f64) -> f64 {
        self.at(self.frac(v) + df)
    }

    fn contains(&self, v: f64) -> bool {
        v >= self.lo && v <= self.hi
    }

    /// The tick labels' format.
    fn label(&self, v: f64) -> String {
        if self.log {
            let s = if v >= 10.0 {
                format!("{v:.0}")
            } else {
                format!("{v:.2}")
            };
            if s.contains('.') {
                s.trim_end_matches('0').trim_end_matches('.').to_string()
            } else {
                s
            }
        } else {
            tick_formatter(&(self.lo..self.hi))(&v)
        }
    }
}

impl Ranged for Reversed {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;

    fn map(&self, v: &f64, limit: (i32, i32)) -> i32 {
        // Far outside the axis (or a non-positive value on a log axis) is pinned a few lengths
        // away, so that nothing overflows.
        let f = self.frac(*v);
        let f = if f.is_nan() { 0.0 } else { f.clamp(-4.0, 5.0) };
        (f64::from(limit.0) + f * f64::from(limit.1 - limit.0)).round() as i32
    }

    fn key_points<H: KeyPointHint>(&self, hint: H) -> Vec<f64> {
        if self.log {
            log_ticks(
                self.lo,
                self.hi,
                hint.max_num_points(),
                hint.weight().allow_light_points(),
            )
        } else {
            RangedCoordf64::from(self.lo..self.hi).key_points(hint)
        }
    }

    fn range(&self) -> Range<f64> {
        self.lo..self.hi
    }
}

/// Ticks of a log axis over `[lo, hi]`: the densest of the mantissa sets 1–1.5–2–3–5–7,
/// 1–2–5, 1 that has at most `max` ticks; `light` (grid lines only): every integer mantissa.
fn log_ticks(lo: f64, hi: f64, max: usize, light: bool) -> Vec<f64> {
    if !(lo > 0.0 && hi > lo && hi.is_finite()) || max == 0 {
        return vec![];
    }
    const LIGHT: &[f64] = &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0];
    const BOLD: [&[f64]; 3] = [&[1.0, 1.5, 2.0, 3.0, 5.0, 7.0], &[1.0, 2.0, 5.0], &[1.0]];
    let ticks = |set: &[f64]| -> Vec<f64> {
        let (k0, k1) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
        (k0..=k1)
            .flat_map(|k| set.iter().map(move |m| m * 10f64.powi(k)))
            .filter(|v| *v >= lo * (1.0 - 1e-9) && *v <= hi * (1.0 + 1e-9))
            .collect()
    };
    let sets: Vec<&[f64]> = if light {
        std::iter::once(LIGHT).chain(BOLD).collect()
    } else {
        BOLD.to_vec()
    };
    for set in sets {
        let t = ticks(set);
        if t.len() <= max {
            return t;
        }
    }
    let t = ticks(&[1.0]);
    let step = t.len().div_ceil(max).max(1);
    t.into_iter().step_by(step).collect()
}

/// A chart over a reversed x axis.
type RChart<'a, DB> = ChartOver<'a, DB, Reversed, RangedCoordf64>;

/// A panel in the kit's style ([`panel`]) over a reversed x axis, with `shade` (an x interval)
/// filled behind the grid.
fn reversed_panel<'a, DB: Backend>(
    area: &'a Area<DB>,
    caption: &str,
    x: Reversed,
    y: Range<f64>,
    labels: (&str, &str),
    shade: Option<[f64; 2]>,
) -> Result<RChart<'a, DB>, DrawError> {
    let fy = tick_formatter(&y);
    let fx = |v: &f64| x.label(*v);
    let mut chart = panel_frame(area, caption, x, y.clone())?;
    if let Some([a, c]) = shade {
        let (a, c) = (a.max(x.lo), c.min(x.hi));
        if a < c {
            chart.draw_series(std::iter::once(Rectangle::new(
                [(c, y.end), (a, y.start)],
                fill(DATA_SHADE),
            )))?;
        }
    }
    panel_mesh(&mut chart, labels, &fx, &fy)?;
    Ok(chart)
}

// ---------------------------------------------------------------------------------------------
// Clipping and thinning (plotters does not clip to the plotting area).

/// The runs of a polyline (x first) inside `x ∈ [lo, hi]`, the ends interpolated at the edges;
/// runs of one point are dropped.
fn clip_x<const N: usize>(pts: &[[f64; N]], lo: f64, hi: f64) -> Vec<Vec<[f64; N]>> {
    let lerp = |a: &[f64; N], b: &[f64; N], t: f64| -> [f64; N] {
        let mut p = *a;
        for (i, v) in p.iter_mut().enumerate() {
            *v = a[i] + (b[i] - a[i]) * t;
        }
        p
    };
    let mut runs = vec![];
    let mut cur: Vec<[f64; N]> = vec![];
    let mut flush = |cur: &mut Vec<[f64; N]>| {
        if cur.len() >= 2 {
            runs.push(std::mem::take(cur));
        } else {
            cur.clear();
        }
    };
    for w in pts.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        let span = if a[0] == b[0] {
            (a[0] >= lo && a[0] <= hi).then_some((0.0, 1.0))
        } else {
            let (ta, tb) = ((lo - a[0]) / (b[0] - a[0]), (hi - a[0]) / (b[0] - a[0]));
            let (t0, t1) = (ta.min(tb).max(0.0), ta.max(tb).min(1.0));
            (t0 <= t1).then_some((t0, t1))
        };
        match span {
            None => flush(&mut cur),
            Some((t0, t1)) => {
                if cur.is_empty() || t0 > 0.0 {
                    flush(&mut cur);
                    cur.push(lerp(a, b, t0));
                }
                cur.push(lerp(a, b, t1));
                if t1 < 1.0 {
                    flush(&mut cur);
                }
            }
        }
    }
    flush(&mut cur);
    runs
}

/// A polyline reduced to the first, the smallest and the largest y of each of `buckets` columns
/// of the axis (in order), and its last point: drawn, it is the full line.
fn decimate(run: &[[f64; 2]], axis: &Reversed, buckets: usize) -> Vec<[f64; 2]> {
    if run.len() <= 3 * buckets {
        return run.to_vec();
    }
    let mut out = Vec::with_capacity(3 * buckets + 1);
    let mut bucket: Option<i64> = None;
    let (mut first, mut lo, mut hi) = (0, 0, 0);
    let flush = |out: &mut Vec<[f64; 2]>, first: usize, lo: usize, hi: usize| {
        let (a, b) = (lo.min(hi), lo.max(hi));
        for i in [first, a, b] {
            if out.last() != Some(&run[i]) {
                out.push(run[i]);
            }
        }
    };
    for (i, p) in run.iter().enumerate() {
        let b = (axis.frac(p[0]) * buckets as f64).floor() as i64;
        if bucket != Some(b) {
            if bucket.is_some() {
                flush(&mut out, first, lo, hi);
            }
            bucket = Some(b);
            (first, lo, hi) = (i, i, i);
        } else {
            if p[1] < run[lo][1] {
                lo = i;
            }
            if p[1] > run[hi][1] {
                hi = i;
            }
        }
    }
    if bucket.is_some() {
        flush(&mut out, first, lo, hi);
    }
    if let Some(last) = run.last() {
        if out.last() != Some(last) {
            out.push(*last);
        }
    }
    out
}

fn finite<const N: usize>(p: &[f64; N]) -> bool {
    p.iter().all(|v| v.is_finite())
}

// ---------------------------------------------------------------------------------------------
// What the figures draw.

/// The nominal flight's points: every step when the result has them, else the thinned rows.
fn flight_points(r: &FlightResult) -> &[TrajectoryPoint] {
    if r.full.points.is_empty() {
        &r.trajectory
    } else {
        &r.full.points
    }
}

/// The range data's Mach interval, when it is one (inline terms without a range have `[0, ∞)`).
fn data_interval(r: &FlightResult) -> Option<[f64; 2]> {
    let [a, b] = r.aero_mach_range;
    (a.is_finite() && b.is_finite() && a >= 0.0 && b > a).then_some([a, b])
}

/// A range shot's box: `(shot, [Mach lo, hi], [amplitude lo, hi])`, finite and ordered.
type ShotBox<'a> = (&'a str, [f64; 2], [f64; 2]);

/// The span of the amplitude angle over a measured α_t interval, deg: the interval itself, or
/// about a trim `α_eq` the span of `|α_t − α_eq|` over it (from 0 when it holds the trim).
fn amplitude_span([a0, a1]: [f64; 2], about: Option<f64>) -> [f64; 2] {
    let (lo, hi) = (a0.min(a1), a0.max(a1));
    match about {
        None => [lo, hi],
        Some(eq) => {
            let (d0, d1) = ((lo - eq).abs(), (hi - eq).abs());
            let low = if (lo..=hi).contains(&eq) {
                0.0
            } else {
                d0.min(d1)
            };
            [low, d0.max(d1)]
        }
    }
}

/// What the α_t figure draws, finite values only, in flight order.
struct AlphaSeries<'a> {
    /// (Mach, α_t deg) of every step.
    trace: Vec<[f64; 2]>,
    /// (Mach, α_t deg) of the peaks.
    peaks: Vec<[f64; 2]>,
    /// (Mach, amplitude deg) of the envelope.
    envelope: Vec<[f64; 2]>,
    /// (Mach, 5 %, 95 %) of the envelope's delta-method band.
    delta: Vec<[f64; 3]>,
    /// (Mach, 5 %, median, 95 %) of the sampled flights.
    sampled: Vec<[f64; 4]>,
    /// The range shots.
    shots: Vec<ShotBox<'a>>,
    /// The data's Mach interval.
    data: Option<[f64; 2]>,
    /// The stop's Mach number.
    stop: Option<f64>,
    /// The amplitude at the stop: (Mach of the last peak, deg).
    last_peak: Option<[f64; 2]>,
    /// The sampled flights at the stop: (5 %, median, 95 %).
    stop_sampled: Option<[f64; 3]>,
    /// The envelope at the stop with its delta-method 5–95 %: (5 %, envelope, 95 %).
    stop_delta: Option<[f64; 3]>,
    /// The trim the amplitudes are about, deg (every series is then of `|α_t − α_eq|`).
    about: Option<f64>,
}

impl<'a> AlphaSeries<'a> {
    fn new(r: &'a FlightResult) -> Self {
        let keep = |v: Vec<[f64; 2]>| -> Vec<[f64; 2]> {
            v.into_iter().filter(|p| finite(p) && p[0] > 0.0).collect()
        };
        let s = &r.stop;
        let triple = |a: Option<f64>, b: Option<f64>, c: Option<f64>| {
            let t = [a?, b?, c?];
            finite(&t).then_some(t)
        };
        AlphaSeries {
            trace: keep(
                flight_points(r)
                    .iter()
                    .map(|p| [p.mach, p.amplitude_rad().to_degrees()])
                    .collect(),
            ),
            peaks: keep(
                r.peaks
                    .iter()
                    .map(|p| [p.mach, p.amplitude_deg()])
                    .collect(),
            ),
            envelope: keep(
                r.envelope
                    .iter()
                    .map(|e| [e.mach, e.amplitude_deg])
                    .collect(),
            ),
            delta: r
                .envelope
                .iter()
                .filter_map(|e| Some([e.mach, e.p05_deg?, e.p95_deg?]))
                .filter(|p| finite(p) && p[0] > 0.0)
                .collect(),
            sampled: r
                .sampled_band
                .iter()
                .map(|b| [b.mach, b.p05_deg, b.median_deg, b.p95_deg])
                .filter(|p| finite(p) && p[0] > 0.0)
                .collect(),
            shots: r
                .range_shots
                .iter()
                .filter(|s| finite(&s.mach_range) && finite(&s.alpha_t_range_deg))
                .map(|s| {
                    let [m0, m1] = s.mach_range;
                    (
                        s.shot.as_str(),
                        [m0.min(m1), m0.max(m1)],
                        amplitude_span(s.alpha_t_range_deg, r.alpha_eq_deg),
                    )
                })
                .filter(|s| s.1[0] > 0.0)
                .collect(),
            data: data_interval(r),
            stop: (s.mach.is_finite() && s.mach > 0.0).then_some(s.mach),
            last_peak: s
                .amplitude_mach
                .zip(s.amplitude_deg)
                .map(|(m, a)| [m, a])
                .filter(finite),
            stop_sampled: triple(s.p05, s.median, s.p95),
            stop_delta: triple(s.delta_p05_deg, s.envelope_deg, s.delta_p95_deg),
            about: r.alpha_eq_deg.filter(|a| a.is_finite()),
        }
    }

    /// The amplitude angle's name on the axis and in the legend.
    fn angle(&self) -> &'static str {
        if self.about.is_some() {
            "|\u{3b1}_t \u{2212} \u{3b1}_eq|"
        } else {
            "\u{3b1}_t"
        }
    }

    /// The Mach numbers the flight covers (trace, peaks, envelope).
    fn flight_machs(&self) -> Option<(f64, f64)> {
        extent(
            self.trace
                .iter()
                .chain(&self.peaks)
                .chain(&self.envelope)
                .map(|p| p[0])
                .chain(self.stop),
        )
    }

    /// The Mach extent of the whole-entry panel: the flight, the shots, and the data's interval
    /// where it is within a factor 1.5 of the flight.
    fn mach_extent(&self) -> Option<(f64, f64)> {
        let flight = self.flight_machs();
        let data = self.data.map(|[a, b]| match flight {
            Some((lo, hi)) => [a.max(lo / 1.5), b.min(hi * 1.5)],
            None => [a, b],
        });
        extent(
            flight
                .into_iter()
                .flat_map(|(a, b)| [a, b])
                .chain(self.shots.iter().flat_map(|s| s.1))
                .chain(data.into_iter().flatten())
                .filter(|m| *m > 0.0),
        )
    }

    /// Top of the α_t axis: the highest value drawn, with headroom for the labels.
    fn alpha_top(&self) -> f64 {
        let top = extent(
            self.trace
                .iter()
                .chain(&self.peaks)
                .chain(&self.envelope)
                .map(|p| p[1])
                .chain(self.delta.iter().map(|p| p[2]))
                .chain(self.sampled.iter().map(|p| p[3]))
                .chain(self.shots.iter().map(|s| s.2[1]))
                .chain(self.stop_sampled.map(|p| p[2]))
                .chain(self.stop_delta.map(|p| p[2])),
        )
        .map_or(1.0, |e| e.1);
        (top.max(0.5) * HEADROOM).min(180.0)
    }

    /// The panels: the whole entry, and the zoom from above the data to the stop when the
    /// data's interval is a small part of the entry.
    fn axes(&self) -> (Reversed, Option<Reversed>) {
        let Some((lo, hi)) = self.mach_extent() else {
            return (Reversed::padded(0.0, 1.0, false, 0.02, 0.02), None);
        };
        let log = hi / lo > LOG_SPAN;
        let whole = Reversed::padded(lo, hi, log, 0.02, 0.055);
        let zoom = self.data.and_then(|[a, b]| {
            let (flo, fhi) = self.flight_machs()?;
            if b < flo || a > fhi {
                return None;
            }
            let top = self.shots.iter().map(|s| s.1[1]).fold(b, f64::max);
            let z_hi = (top * ZOOM_ABOVE).min(fhi);
            let z_lo = self.stop.unwrap_or(flo).min(a.max(flo / 1.5));
            let narrow = log && (z_hi / z_lo).ln() < ZOOM_FRACTION * (hi / lo).ln();
            (narrow && z_hi > z_lo).then(|| Reversed::padded(z_lo, z_hi, false, 0.02, 0.055))
        });
        (whole, zoom)
    }
}

/// The flight's figures.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum FlightFigure {
    /// α_t and its envelope vs Mach.
    Alpha,
    /// Altitude–velocity and dynamic pressure.
    Path,
}

impl FlightFigure {
    const ALL: [FlightFigure; 2] = [FlightFigure::Alpha, FlightFigure::Path];
}

impl Figure<FlightResult> for FlightFigure {
    fn slug(&self) -> &'static str {
        match self {
            FlightFigure::Alpha => "flight-alpha",
            FlightFigure::Path => "flight-path",
        }
    }

    fn title(&self) -> &'static str {
        match self {
            FlightFigure::Alpha => "Total angle of attack along the entry vs Mach number",
            FlightFigure::Path => "Altitude\u{2013}velocity and dynamic pressure",
        }
    }

    fn caption(&self, r: &FlightResult) -> String {
        match self {
            FlightFigure::Alpha => alpha_caption(r),
            FlightFigure::Path => path_caption(r),
        }
    }

    fn size_px(&self, r: &FlightResult) -> (u32, u32) {
        match self {
            FlightFigure::Alpha if AlphaSeries::new(r).axes().1.is_none() => ALPHA_SINGLE_SIZE_PX,
            FlightFigure::Alpha => ALPHA_SIZE_PX,
            FlightFigure::Path => PATH_SIZE_PX,
        }
    }

    /// Drawn at the PNG's width and scaled into the page, so that the page shows the PNG's
    /// layout (the α_t figure's labels are placed for it).
    fn placement(&self) -> Placement {
        Placement::Scaled {
            canvas_w: ALPHA_SIZE_PX.0,
        }
    }

    fn draw_content<DB: Backend>(&self, r: &FlightResult, area: &Area<DB>) -> Drawn {
        match self {
            FlightFigure::Alpha if r.alpha_eq_deg.is_some() => alpha_figure(
                r,
                area,
                "Amplitude about the trim along the flight vs Mach number",
            ),
            FlightFigure::Alpha => alpha_figure(r, area, self.title()),
            FlightFigure::Path => path_figure(r, area, self.title()),
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Figure 1: α_t vs Mach.

/// "a–b" of a Mach interval.
fn mach_words([a, b]: [f64; 2]) -> String {
    format!("M {a:.2}\u{2013}{b:.2}")
}

fn alpha_figure<DB: Backend>(r: &FlightResult, area: &Area<DB>, title: &str) -> Drawn {
    let s = AlphaSeries::new(r);
    let mut keys = vec![];
    if !s.trace.is_empty() {
        keys.push((Key::Line(TRACE), format!("6-DoF {}", s.angle())));
    }
    if !s.peaks.is_empty() {
        keys.push((Key::Point(style::FIT), "6-DoF peaks".to_string()));
    }
    if !s.envelope.is_empty() {
        keys.push((
            Key::Line(style::ENVELOPE),
            "energy-method envelope".to_string(),
        ));
    }
    if !s.delta.is_empty() {
        keys.push((
            Key::Band(DELTA_BAND),
            "delta method 5\u{2013}95 %".to_string(),
        ));
    }
    if !s.sampled.is_empty() {
        keys.push((Key::Line(SAMPLED), "sampled flights: median".to_string()));
        keys.push((Key::Dashed(SAMPLED), "sampled 5\u{2013}95 %".to_string()));
    }
    if !s.shots.is_empty() {
        keys.push((
            Key::Band(SHOT_FILL),
            format!("range shots (Mach \u{d7} {} covered)", s.angle()),
        ));
    }
    if let Some(d) = s.data {
        keys.push((
            Key::Band(DATA_SHADE),
            format!("range data's Mach interval ({})", mach_words(d)),
        ));
    }
    if s.stop_sampled.is_some() {
        keys.push((
            Key::PointOwnBar(SAMPLED),
            "at the stop: sampled median, 5\u{2013}95 %".to_string(),
        ));
    }
    if s.stop_delta.is_some() {
        keys.push((
            Key::PointOwnBar(style::ENVELOPE),
            "at the stop: envelope, delta 5\u{2013}95 %".to_string(),
        ));
    }
    let body = frame(area, title, &keys)?;
    if s.trace.is_empty() && s.peaks.is_empty() && s.envelope.is_empty() {
        return note(&body, "", "no trajectory point with finite values to draw");
    }
    let (whole, zoom) = s.axes();
    let y = 0.0..s.alpha_top();
    let at_stop = stop_words(r);
    let whole_words = if s.about.is_some() {
        "Whole flight"
    } else {
        "Whole entry"
    };
    match zoom {
        None => {
            let caption = if whole.log {
                format!("{whole_words} (log Mach axis){at_stop}")
            } else {
                format!("{whole_words}{at_stop}")
            };
            AlphaPanel {
                s: &s,
                r,
                axis: whole,
                y,
                detail: true,
            }
            .draw(&body, &caption)
        }
        Some(z) => {
            let (_, h) = body.dim_in_pixel();
            let (top, bottom) = body.split_vertically((f64::from(h) * 0.45) as i32);
            AlphaPanel {
                s: &s,
                r,
                axis: whole,
                y: y.clone(),
                detail: false,
            }
            .draw(&top, "Whole entry (log Mach axis)")?;
            let caption = format!(
                "From M {:.1} into the range data to the stop{at_stop}",
                z.hi
            );
            AlphaPanel {
                s: &s,
                r,
                axis: z,
                y,
                detail: true,
            }
            .draw(&bottom, &caption)
        }
    }
}

/// ": A = 9.71° at the stop (sampled 5–95 % 8.22–11.00°)" for a panel caption, or "".
fn stop_words(r: &FlightResult) -> String {
    let Some(a) = r.stop.amplitude_deg.filter(|a| a.is_finite()) else {
        return String::new();
    };
    let mut s = match r.stop.alpha_eq_deg.filter(|e| e.is_finite()) {
        Some(eq) => format!(": A = {a:.2}\u{b0} about \u{3b1}_eq = {eq:.1}\u{b0} at the stop"),
        None => format!(": A = {a:.2}\u{b0} at the stop"),
    };
    if let (Some(lo), Some(hi)) = (r.stop.p05, r.stop.p95) {
        if lo.is_finite() && hi.is_finite() {
            s.push_str(&format!(
                " (sampled 5\u{2013}95 % {lo:.2}\u{2013}{hi:.2}\u{b0})"
            ));
        }
    }
    s
}

/// Rows of the labels in an α_t panel's headroom, px below the top.
const LABEL_ROWS: (i32, i32) = (6, 28);

/// One α_t panel over `axis`; `detail`: the zoom (shot names, data label, the stop's bars).
struct AlphaPanel<'a> {
    s: &'a AlphaSeries<'a>,
    r: &'a FlightResult,
    axis: Reversed,
    y: Range<f64>,
    detail: bool,
}

impl AlphaPanel<'_> {
    /// The panel in `area` under `caption`.
    fn draw<DB: Backend>(&self, area: &Area<DB>, caption: &str) -> Drawn {
        let mut chart = reversed_panel(
            area,
            caption,
            self.axis,
            self.y.clone(),
            (X_LABEL, &format!("{} (deg)", self.s.angle())),
            self.s.data,
        )?;
        self.data(&mut chart)?;
        self.labels(&mut chart)?;
        self.stop(&mut chart)?;
        self.missing(&mut chart)
    }

    /// The range shots' boxes, the delta-method band, the trace, the sampled band, the envelope and the peaks.
    fn data<DB: Backend>(&self, chart: &mut RChart<'_, DB>) -> Drawn {
        let (s, axis) = (self.s, self.axis);
        let (lo, hi) = (axis.lo, axis.hi);
        // The range shots: boxes of the Mach and α_t each covered (the data the terms came from).
        for (_, [m0, m1], [a0, a1]) in &s.shots {
            let (m0, m1) = (m0.max(lo), m1.min(hi));
            if m0 < m1 {
                chart.draw_series(std::iter::once(Rectangle::new(
                    [(m1, *a1), (m0, *a0)],
                    fill(SHOT_FILL),
                )))?;
            }
        }
        for (_, [m0, m1], [a0, a1]) in &s.shots {
            let (m0, m1) = (m0.max(lo), m1.min(hi));
            if m0 < m1 {
                chart.draw_series(std::iter::once(Rectangle::new(
                    [(m1, *a1), (m0, *a0)],
                    stroke(style::MUTED, 1),
                )))?;
            }
        }
        // The delta-method band, then the trace over it, then the curves.
        for run in clip_x(&s.delta, lo, hi) {
            let mut poly: Vec<(f64, f64)> = run.iter().map(|p| (p[0], p[2])).collect();
            poly.extend(run.iter().rev().map(|p| (p[0], p[1])));
            chart.draw_series(std::iter::once(Polygon::new(poly, fill(DELTA_BAND))))?;
        }
        for run in clip_x(&s.trace, lo, hi) {
            chart.draw_series(LineSeries::new(
                decimate(&run, &axis, TRACE_BUCKETS)
                    .into_iter()
                    .map(|p| (p[0], p[1])),
                stroke(TRACE, 1),
            ))?;
        }
        for run in clip_x(&s.sampled, lo, hi) {
            for k in [1, 3] {
                chart.draw_series(DashedLineSeries::new(
                    run.iter().map(|p| (p[0], p[k])).collect::<Vec<_>>(),
                    9,
                    6,
                    stroke(SAMPLED, style::CURVE_W),
                ))?;
            }
            chart.draw_series(LineSeries::new(
                run.iter().map(|p| (p[0], p[2])),
                stroke(SAMPLED, style::CURVE_W),
            ))?;
        }
        for run in clip_x(&s.envelope, lo, hi) {
            chart.draw_series(LineSeries::new(
                run.iter().map(|p| (p[0], p[1])),
                stroke(style::ENVELOPE, style::CURVE_W + 1),
            ))?;
        }
        chart.draw_series(
            s.peaks
                .iter()
                .filter(|p| axis.contains(p[0]))
                .map(|p| Circle::new((p[0], p[1]), 3, fill(style::FIT))),
        )?;
        Ok(())
    }

    /// Where the coefficients are held, the data's interval and (in the zoom) the shots' names.
    fn labels<DB: Backend>(&self, chart: &mut RChart<'_, DB>) -> Drawn {
        let (s, axis, y, detail) = (self.s, self.axis, self.y.clone(), self.detail);
        let (lo, hi) = (axis.lo, axis.hi);
        let label = |px: f64, c: &'static RGBColor, h: HPos| text_style(px, c, h, VPos::Top);
        let (row1, row2) = LABEL_ROWS;
        // Where the coefficients are held (above the data's interval: the whole entry, usually).
        if let Some([a, b]) = s.data {
            if b < hi {
                let words = if detail {
                    format!("\u{2190} coefficients held at their M {b:.2} values")
                } else {
                    format!("coefficients held at their M {b:.2} values (extrapolated) \u{2192}")
                };
                // Left of the data's edge when the held part has room for the words; else right of
                // it, under the data's label, the arrow still pointing at the held part.
                let (x, h, row) = if !detail {
                    (axis.at(0.01), HPos::Left, row1)
                } else if axis.frac(b) >= HELD_LABEL_ROOM {
                    (axis.shifted(b, -0.008), HPos::Right, row1)
                } else {
                    (axis.shifted(b, 0.008), HPos::Left, row2)
                };
                chart.draw_series(std::iter::once(
                    EmptyElement::at((x, y.end))
                        + Text::new(words, (0, row), label(style::NOTE_PX, &style::MUTED, h)),
                ))?;
            }
            if detail && b <= hi && a.max(lo) < b {
                chart.draw_series(std::iter::once(
                    EmptyElement::at((axis.shifted(b.min(hi), 0.008), y.end))
                        + Text::new(
                            format!("range data {}", mach_words([a, b])),
                            (0, row1),
                            label(style::NOTE_PX, &style::MUTED, HPos::Left),
                        ),
                ))?;
            }
        }
        if detail {
            for (name, [m0, m1], [_, a1]) in &s.shots {
                let x = m1.min(hi);
                if x > lo && *m0 < hi {
                    chart.draw_series(std::iter::once(
                        EmptyElement::at((axis.shifted(x, 0.004), *a1))
                            + Text::new(
                                name.to_string(),
                                (0, -2),
                                text_style(style::NOTE_PX, &style::MUTED, HPos::Left, VPos::Bottom),
                            ),
                    ))?;
                }
            }
        }
        Ok(())
    }

    /// The stop, its amplitude (the last peak, ringed) and (in the zoom) its spreads.
    fn stop<DB: Backend>(&self, chart: &mut RChart<'_, DB>) -> Drawn {
        let (s, r, axis, y, detail) = (self.s, self.r, self.axis, self.y.clone(), self.detail);
        let label = |px: f64, c: &'static RGBColor, h: HPos| text_style(px, c, h, VPos::Top);
        let row2 = LABEL_ROWS.1;
        if let Some(m) = s.stop.filter(|m| axis.contains(*m)) {
            chart.draw_series(DashedLineSeries::new(
                [(m, y.start), (m, y.end)],
                6,
                5,
                stroke(style::INK, 1),
            ))?;
            chart.draw_series(std::iter::once(
                EmptyElement::at((axis.shifted(m, -0.006), y.end))
                    + Text::new(
                        format!("stop: {}", r.stop.condition),
                        (0, row2),
                        label(style::NOTE_PX, &style::INK, HPos::Right),
                    ),
            ))?;
            if let Some(p) = s.last_peak.filter(|p| axis.contains(p[0])) {
                chart.draw_series(std::iter::once(Circle::new(
                    (p[0], p[1]),
                    7,
                    stroke(style::FIT, 2),
                )))?;
            }
            if detail {
                // Side by side right of the stop line, the sampled flights' first.
                let bars = [(s.stop_sampled, SAMPLED), (s.stop_delta, style::ENVELOPE)];
                let drawn = bars.into_iter().filter_map(|(b, c)| Some((b?, c)));
                for (k, ([p05, mid, p95], c)) in drawn.enumerate() {
                    let x = axis.shifted(m, 0.014 + 0.016 * k as f64);
                    let (xa, xb) = (axis.shifted(x, -0.004), axis.shifted(x, 0.004));
                    chart.draw_series(std::iter::once(PathElement::new(
                        vec![(x, p05), (x, p95)],
                        stroke(c, 2),
                    )))?;
                    for v in [p05, p95] {
                        chart.draw_series(std::iter::once(PathElement::new(
                            vec![(xa, v), (xb, v)],
                            stroke(c, 2),
                        )))?;
                    }
                    chart.draw_series(std::iter::once(Circle::new((x, mid), 5, fill(c))))?;
                }
            }
        }
        Ok(())
    }

    /// What is missing, said where it would be.
    fn missing<DB: Backend>(&self, chart: &mut RChart<'_, DB>) -> Drawn {
        let (s, r, axis, y) = (self.s, self.r, self.axis, self.y.clone());
        let label = |px: f64, c: &'static RGBColor, h: HPos| text_style(px, c, h, VPos::Top);
        let row2 = LABEL_ROWS.1;
        let no_peak = match s.about {
            Some(_) => format!("no peak of {}", s.angle()),
            None => "no \u{3b1}_t peak".to_string(),
        };
        let mut missing: Vec<&str> = vec![];
        if s.peaks.is_empty() {
            missing.push(&no_peak);
        }
        if s.envelope.is_empty() {
            missing.push("no energy-method envelope");
        }
        if r.samples > 0 && s.sampled.is_empty() {
            missing.push("no sampled band");
        }
        if !missing.is_empty() {
            chart.draw_series(std::iter::once(
                EmptyElement::at((axis.at(0.01), y.end))
                    + Text::new(
                        missing.join("; "),
                        (0, row2),
                        label(style::NOTE_PX, &style::FLAGGED, HPos::Left),
                    ),
            ))?;
        }
        Ok(())
    }
}

fn alpha_caption(r: &FlightResult) -> String {
    let s = AlphaSeries::new(r);
    let (whole, zoom) = s.axes();
    let mut c = match s.about {
        Some(eq) => format!(
            "The amplitude about the trim, |\u{3b1}_t \u{2212} \u{3b1}_eq|, of the nominal 6-DoF \
             flight against Mach number, \u{3b1}_eq the zero of the flown C_m followed from the \
             source's stable trim ({eq:.2}\u{b0}); the flight runs left to right (entry left, \
             stop right)"
        ),
        None => String::from(
            "\u{3b1}_t of the nominal 6-DoF flight against Mach number; the flight runs left to \
             right (entry left, stop right)",
        ),
    };
    match zoom {
        Some(z) => c.push_str(&format!(
            ". Top: the whole entry, log Mach axis; bottom: Mach {:.1} to the stop, linear. ",
            z.hi
        )),
        None if whole.log => c.push_str(", log Mach axis. "),
        None => c.push_str(". "),
    }
    if !s.trace.is_empty() {
        c.push_str(&format!(
            "Light blue: the 6-DoF {} ({} steps); ",
            s.angle(),
            s.trace.len()
        ));
    }
    if !s.peaks.is_empty() {
        c.push_str(&format!("blue dots: its {} peaks; ", s.peaks.len()));
    } else {
        c.push_str(&format!("no peak of {}; ", s.angle()));
    }
    if s.envelope.is_empty() {
        c.push_str(
            "no energy-method envelope (the oscillation never turned adiabatic, or no peak \
             followed); ",
        );
    } else {
        c.push_str("orange: the energy-method envelope");
        if let Some(t) = r.adiabatic_from_t_s.filter(|t| t.is_finite()) {
            c.push_str(&format!(
                " from the first peak after the oscillation turns adiabatic (t = {t:.1} s)"
            ));
        }
        if s.delta.is_empty() {
            c.push_str(", without a delta-method band (no covariance); ");
        } else {
            c.push_str(", shaded: its delta-method 5\u{2013}95 %; ");
        }
    }
    if !s.sampled.is_empty() {
        c.push_str(&format!(
            "green: median (solid) and 5\u{2013}95 % (dashed) of the peak amplitude of {} \
             sampled flights (seed {})",
            r.stop.samples.unwrap_or(r.samples),
            r.seed
        ));
        if let (Some(last), Some(stop)) = (s.sampled.last(), s.stop) {
            if last[0] > stop * 1.02 {
                c.push_str(&format!(", to Mach {:.2} (its last point)", last[0]));
            }
        }
        c.push_str("; ");
    } else if r.samples > 0 {
        c.push_str("no sampled band (no Mach point had a peak in most sampled flights); ");
    } else {
        c.push_str("no sampled flights (--samples draws their band); ");
    }
    if !s.shots.is_empty() {
        let names: Vec<&str> = s.shots.iter().map(|b| b.0).collect();
        c.push_str(&format!(
            "grey boxes: the Mach and \u{3b1}_t ranges of the range shots the aerodynamics came \
             from ({}); ",
            names.join(", ")
        ));
    }
    match s.data {
        Some(d) => c.push_str(&format!(
            "pale blue: the data's Mach interval ({}), outside which the coefficients are held \
             at its end values; ",
            mach_words(d)
        )),
        None => c.push_str("the aerodynamics give no Mach interval; "),
    }
    match s.stop {
        Some(m) => {
            c.push_str(&format!("dashed vertical: the stop (Mach {m:.2})"));
            if s.last_peak.is_some() {
                c.push_str("; ringed: the last peak, the amplitude at the stop");
            }
            if s.stop_sampled.is_some() || s.stop_delta.is_some() {
                c.push_str(
                    "; beside it the 5\u{2013}95 % there of the sampled flights (green) and of \
                     the delta method (orange)",
                );
            }
            c.push('.');
        }
        None => c.push_str("the stop's Mach number is not known."),
    }
    c
}

// ---------------------------------------------------------------------------------------------
// Figure 2: altitude–velocity and dynamic pressure.

/// A marked point of the path.
#[derive(Debug, Clone, Copy)]
struct Mark {
    t_s: f64,
    altitude_km: f64,
    speed_km_s: f64,
    q_kpa: f64,
    mach: f64,
}

impl Mark {
    fn of(p: &TrajectoryPoint) -> Self {
        Mark {
            t_s: p.t_s,
            altitude_km: p.altitude_m / 1000.0,
            speed_km_s: p.speed_m_s / 1000.0,
            q_kpa: p.dynamic_pressure_pa / 1000.0,
            mach: p.mach,
        }
    }

    fn ok(&self) -> bool {
        finite(&[
            self.t_s,
            self.altitude_km,
            self.speed_km_s,
            self.q_kpa,
            self.mach,
        ])
    }

    fn lerp(a: &Mark, b: &Mark, f: f64) -> Mark {
        let l = |x: f64, y: f64| x + (y - x) * f;
        Mark {
            t_s: l(a.t_s, b.t_s),
            altitude_km: l(a.altitude_km, b.altitude_km),
            speed_km_s: l(a.speed_km_s, b.speed_km_s),
            q_kpa: l(a.q_kpa, b.q_kpa),
            mach: l(a.mach, b.mach),
        }
    }
}

/// The first time the Mach number falls through `level` (interpolated), if the flight starts
/// above it.
fn falls_through(path: &[Mark], level: f64) -> Option<Mark> {
    if path.first()?.mach <= level {
        return None;
    }
    path.windows(2).find_map(|w| {
        let (a, b) = (&w[0], &w[1]);
        (a.mach > level && b.mach <= level)
            .then(|| Mark::lerp(a, b, (level - a.mach) / (b.mach - a.mach)))
    })
}

/// The runs of the path inside the data's Mach interval.
fn inside_runs(path: &[Mark], [a, b]: [f64; 2]) -> Vec<Vec<Mark>> {
    let mut runs: Vec<Vec<Mark>> = vec![];
    let mut cur = vec![];
    for p in path {
        if p.mach >= a && p.mach <= b {
            cur.push(*p);
        } else if !cur.is_empty() {
            runs.push(std::mem::take(&mut cur));
        }
    }
    if !cur.is_empty() {
        runs.push(cur);
    }
    runs
}

/// The path's marked points: the entry, where the Mach falls into (and out of) the data's
/// interval, the largest dynamic pressure, the stop.
struct PathMarks {
    entry: Option<Mark>,
    into_data: Option<Mark>,
    below_data: Option<Mark>,
    max_q: Option<Mark>,
    stop: Option<Mark>,
}

impl PathMarks {
    fn new(path: &[Mark], data: Option<[f64; 2]>) -> Self {
        PathMarks {
            entry: path.first().copied(),
            into_data: data.and_then(|[_, b]| falls_through(path, b)),
            below_data: data.and_then(|[a, _]| falls_through(path, a)),
            max_q: path
                .iter()
                .copied()
                .max_by(|a, b| a.q_kpa.total_cmp(&b.q_kpa)),
            stop: path.last().copied(),
        }
    }
}

/// Mach numbers labelled along the altitude–velocity path (those the flight passes well above
/// the data's interval, where the labels have room).
const PATH_MACH_LABELS: [f64; 5] = [30.0, 20.0, 10.0, 5.0, 3.0];

fn path_figure<DB: Backend>(r: &FlightResult, area: &Area<DB>, title: &str) -> Drawn {
    let path: Vec<Mark> = flight_points(r)
        .iter()
        .map(Mark::of)
        .filter(Mark::ok)
        .collect();
    let data = data_interval(r);
    let mut keys = vec![(Key::Line(style::FIT), "6-DoF flight".to_string())];
    let runs = data.map_or(vec![], |d| inside_runs(&path, d));
    if let Some(d) = data.filter(|_| !runs.is_empty()) {
        keys.push((
            Key::Line(style::INK),
            format!("within the range data's Mach interval ({})", mach_words(d)),
        ));
    }
    let body = frame(area, title, &keys)?;
    let (_, h) = body.dim_in_pixel();
    let (top, bottom) = body.split_vertically((f64::from(h) * 0.56) as i32);
    if path.len() < 2 {
        note(
            &top,
            "Altitude vs speed",
            "no trajectory point with finite values to draw",
        )?;
        return note(
            &bottom,
            "Dynamic pressure vs time",
            "no trajectory point with finite values to draw",
        );
    }
    let marks = PathMarks::new(&path, data);
    altitude_speed(&top, &path, &runs, &marks)?;
    pressure_time(&bottom, &path, &runs, &marks)
}

/// The shape of a marked point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Shape {
    /// Filled circle (the entry).
    Dot,
    /// Ring (the largest dynamic pressure).
    Ring,
    /// Triangle (the Mach number falls into, or below, the data's interval).
    Triangle,
    /// Square (the stop).
    Square,
}

/// A marker of `shape` at data point `at`, moved by `offset` px.
fn draw_shape<DB: Backend, X: Ranged<ValueType = f64>>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<X, RangedCoordf64>>,
    at: (f64, f64),
    offset: (i32, i32),
    shape: Shape,
) -> Drawn {
    let e = EmptyElement::at(at);
    let (x, y) = offset;
    match shape {
        Shape::Dot => chart.draw_series(std::iter::once(
            e + Circle::new((x, y), 6, fill(style::FIT)),
        ))?,
        Shape::Ring => chart.draw_series(std::iter::once(
            e + Circle::new((x, y), 7, stroke(style::FIT, 2)),
        ))?,
        Shape::Triangle => chart.draw_series(std::iter::once(
            e + TriangleMarker::new((x, y), 8, fill(style::INK)),
        ))?,
        Shape::Square => chart.draw_series(std::iter::once(
            e + Rectangle::new([(x - 6, y - 6), (x + 6, y + 6)], fill(style::INK)),
        ))?,
    };
    Ok(())
}

/// Text at data point `at`, moved by `offset` px.
fn draw_words<DB: Backend, X: Ranged<ValueType = f64>>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<X, RangedCoordf64>>,
    at: (f64, f64),
    offset: (i32, i32),
    words: &str,
    (h, v): (HPos, VPos),
) -> Drawn {
    chart.draw_series(std::iter::once(
        EmptyElement::at(at)
            + Text::new(
                words.to_string(),
                offset,
                text_style(style::NOTE_PX, &style::INK, h, v),
            ),
    ))?;
    Ok(())
}

/// The marks' words, one row each with its shape, in a block at the upper right of the chart
/// (`corner`: its upper-right data point): the end of an entry is crowded, its upper right empty.
fn marks_block<DB: Backend, X: Ranged<ValueType = f64>>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<X, RangedCoordf64>>,
    corner: (f64, f64),
    rows: &[(Shape, String)],
) -> Drawn {
    let f: TextStyle = style::font(style::NOTE_PX).into();
    let mut w = 0i32;
    for (_, s) in rows {
        let (tw, _) = chart.plotting_area().estimate_text_size(s, &f)?;
        w = w.max(tw as i32);
    }
    for (i, (shape, s)) in rows.iter().enumerate() {
        let y = 18 + 26 * i as i32;
        draw_shape(chart, corner, (-w - 34, y), *shape)?;
        draw_words(chart, corner, (-w - 16, y), s, (HPos::Left, VPos::Center))?;
    }
    Ok(())
}

fn altitude_speed<DB: Backend>(
    area: &Area<DB>,
    path: &[Mark],
    runs: &[Vec<Mark>],
    marks: &PathMarks,
) -> Drawn {
    let (vlo, vhi) = extent(path.iter().map(|p| p.speed_km_s)).unwrap_or((0.0, 1.0));
    let axis = Reversed::padded(vlo.min(0.0), vhi, false, 0.03, 0.03);
    let hr = extent(path.iter().map(|p| p.altitude_km)).unwrap_or((0.0, 1.0));
    let y = 0.0_f64.min(hr.0)..(hr.1 * 1.06).max(hr.0 + 1.0);
    let mut chart = reversed_panel(
        area,
        "Altitude vs speed",
        axis,
        y.clone(),
        ("speed V (km/s)  (flight \u{2192})", "altitude h (km)"),
        None,
    )?;
    chart.draw_series(LineSeries::new(
        path.iter().map(|p| (p.speed_km_s, p.altitude_km)),
        stroke(style::FIT, style::CURVE_W),
    ))?;
    for run in runs {
        chart.draw_series(LineSeries::new(
            run.iter().map(|p| (p.speed_km_s, p.altitude_km)),
            stroke(style::INK, style::CURVE_W + 2),
        ))?;
    }
    // Mach numbers along the path, well above the data (the end is crowded with the marks).
    let top_data = marks.into_data.map_or(0.0, |m| m.mach * 1.6);
    for m in PATH_MACH_LABELS.iter().filter(|m| **m > top_data) {
        if let Some(p) = falls_through(path, *m) {
            chart.draw_series(std::iter::once(
                EmptyElement::at((p.speed_km_s, p.altitude_km))
                    + Circle::new((0, 0), 3, fill(style::MUTED))
                    + Text::new(
                        format!("M {m:.0}"),
                        (8, -4),
                        text_style(style::NOTE_PX, &style::MUTED, HPos::Left, VPos::Bottom),
                    ),
            ))?;
        }
    }
    let at = |m: &Mark| (m.speed_km_s, m.altitude_km);
    if let Some(m) = &marks.entry {
        draw_shape(&mut chart, at(m), (0, 0), Shape::Dot)?;
        let w = format!(
            "entry: h {:.0} km, V {:.2} km/s, M {:.1}",
            m.altitude_km, m.speed_km_s, m.mach
        );
        draw_words(&mut chart, at(m), (12, 0), &w, (HPos::Left, VPos::Center))?;
    }
    let mut rows = vec![];
    let words = |m: &Mark| {
        format!(
            "M {:.2}, t {:.1} s, h {:.1} km, V {:.2} km/s, q {:.2} kPa",
            m.mach, m.t_s, m.altitude_km, m.speed_km_s, m.q_kpa
        )
    };
    for (m, shape, what) in [
        (
            &marks.into_data,
            Shape::Triangle,
            "into the data's Mach interval",
        ),
        (
            &marks.below_data,
            Shape::Triangle,
            "below the data's Mach interval",
        ),
        (&marks.stop, Shape::Square, "stop"),
    ] {
        if let Some(m) = m {
            draw_shape(&mut chart, at(m), (0, 0), shape)?;
            rows.push((shape, format!("{what}: {}", words(m))));
        }
    }
    marks_block(&mut chart, (axis.lo, y.end), &rows)
}

fn pressure_time<DB: Backend>(
    area: &Area<DB>,
    path: &[Mark],
    runs: &[Vec<Mark>],
    marks: &PathMarks,
) -> Drawn {
    let x = padded(extent(path.iter().map(|p| p.t_s)), 0.02);
    let qhi = extent(path.iter().map(|p| p.q_kpa)).map_or(1.0, |e| e.1);
    let y = 0.0..(qhi * 1.15).max(1e-3);
    let mut chart = panel(
        area,
        "Dynamic pressure vs time",
        x,
        y,
        "time from entry t (s)",
        "dynamic pressure q (kPa)",
    )?;
    chart.draw_series(LineSeries::new(
        path.iter().map(|p| (p.t_s, p.q_kpa)),
        stroke(style::FIT, style::CURVE_W),
    ))?;
    for run in runs {
        chart.draw_series(LineSeries::new(
            run.iter().map(|p| (p.t_s, p.q_kpa)),
            stroke(style::INK, style::CURVE_W + 2),
        ))?;
    }
    let at = |m: &Mark| (m.t_s, m.q_kpa);
    if let Some(m) = &marks.max_q {
        draw_shape(&mut chart, at(m), (0, 0), Shape::Ring)?;
        let w = format!(
            "largest q {:.2} kPa: t {:.1} s, M {:.1}, h {:.1} km",
            m.q_kpa, m.t_s, m.mach, m.altitude_km
        );
        draw_words(
            &mut chart,
            at(m),
            (0, -14),
            &w,
            (HPos::Center, VPos::Bottom),
        )?;
    }
    for (m, shape) in [
        (&marks.into_data, Shape::Triangle),
        (&marks.below_data, Shape::Triangle),
        (&marks.stop, Shape::Square),
    ] {
        if let Some(m) = m {
            draw_shape(&mut chart, at(m), (0, 0), shape)?;
        }
    }
    Ok(())
}

fn path_caption(r: &FlightResult) -> String {
    let mut c = String::from(
        "The nominal 6-DoF flight's path. Top: altitude against speed, the speed falling to the \
         right (the flight runs left to right), with Mach numbers marked along it; bottom: the \
         dynamic pressure \u{bd}\u{3c1}V\u{b2} against time from entry, its largest value \
         ringed. ",
    );
    match data_interval(r) {
        Some(d) => c.push_str(&format!(
            "Black, thick: the part of the flight within the range data's Mach interval ({}); \
             the triangle where the Mach number falls into it (above it the coefficients are \
             held at its Mach {:.2} values); ",
            mach_words(d),
            d[1]
        )),
        None => c.push_str("The aerodynamics give no Mach interval; "),
    }
    c.push_str(&format!(
        "the square: the stop ({}); the values at these points are listed at the upper right \
         of the top panel.",
        if r.stop.condition.is_empty() {
            "condition unknown"
        } else {
            &r.stop.condition
        }
    ));
    c
}

// ---------------------------------------------------------------------------------------------
// Files.

/// Write the flight's PNG figures into `dir`: `<name>-flight-alpha.png` (α_t and its envelope vs
/// Mach) and `<name>-flight-path.png` (altitude–velocity and dynamic pressure); returns their
/// paths.
pub fn write_figures(r: &FlightResult, dir: &Path) -> Result<Vec<PathBuf>, String> {
    let stem = super::file_stem(&r.name);
    let mut out = vec![];
    for fig in FlightFigure::ALL {
        let p = dir.join(format!("{stem}-{}.png", fig.slug()));
        super::kit::write_png(&fig, r, &p).map_err(|e| e.to_string())?;
        out.push(p);
    }
    Ok(out)
}

/// Write the flight's PDF: the flight in a few lines, the answer, the warnings, the figures and
/// the similitude table.
pub fn write_pdf(r: &FlightResult, pdf: &Path) -> Result<(), String> {
    let pages = pdf_pages(r).map_err(|e| e.to_string())?;
    let info = pdf::DocumentInfo {
        title: format!("rangefit flight: {}", r.name),
        subject: format!(
            "flight {} with the aerodynamics of {}",
            r.name, r.aero_source
        ),
        creator: super::kit::creator(),
        created_utc: None,
    };
    super::kit::write_pdf(pdf, pages, &info)
        .map(|_| ())
        .map_err(|e| e.to_string())
}

/// The PDF's pages (SVG).
fn pdf_pages(r: &FlightResult) -> Result<Vec<String>, super::ReportError> {
    let mut doc = Document::new(&format!("rangefit flight \u{2014} {}", r.name));
    doc.title(&format!("Flight: {}", r.name));
    doc.paragraph(
        "The full-scale vehicle flown through its entry by the project's 6-DoF (non-rolling \
         equations of motion over a spherical, non-rotating planet, the air of the altitude, \
         point-mass gravity) with the aerodynamics identified in the range; the amplitude of the \
         oscillation by the energy method along the same path, with its delta-method band from \
         the terms' covariance; and, with samples, the flight re-flown with the terms drawn from \
         their covariance.",
        BODY,
        true,
    );
    doc.space(6.0);
    doc.key_values(&facts(r), MARGIN_X + 230.0);
    doc.heading("Answer");
    doc.paragraph(&sentence(&r.statement()), BODY, false);
    doc.heading("Warnings");
    if r.warnings.is_empty() {
        doc.paragraph("None.", BODY, true);
    }
    for w in &r.warnings {
        doc.paragraph(&format!("\u{26a0} WARNING: {}", sentence(w)), BODY, false);
        doc.space(4.0);
    }
    for (i, fig) in FlightFigure::ALL.iter().enumerate() {
        doc.push_page(figure_page(fig, i + 1, r)?);
    }
    similitude_section(&mut doc, r);
    Ok(doc.finish(&r.tool))
}

/// `s` with a capital and a full stop; a sentence that opens with a symbol (α_t, q_∞) keeps it
/// (`Α_t` would be another letter).
fn sentence(s: &str) -> String {
    let mut c = s.chars();
    let mut out = match c.next() {
        Some(f) if f.is_ascii_lowercase() && !s[1..].starts_with('_') => {
            f.to_uppercase().chain(c).collect()
        }
        Some(f) => std::iter::once(f).chain(c).collect(),
        None => String::new(),
    };
    if !out.ends_with('.') {
        out.push('.');
    }
    out
}

/// A number or "—".
fn num(v: Option<f64>, f: impl Fn(f64) -> String) -> String {
    v.filter(|v| v.is_finite()).map_or("\u{2014}".into(), f)
}

/// The key–value block of the first page.
fn facts(r: &FlightResult) -> Vec<(&'static str, String)> {
    let v = &r.vehicle;
    let e = &r.entry;
    let s = &r.stop;
    let pts = flight_points(r);
    let entry_mach = pts.first().map(|p| p.mach);
    let range_km = pts.last().map(|p| p.range_m / 1000.0);
    let data = match data_interval(r) {
        Some(d) => format!(
            "Mach {:.2}\u{2013}{:.2} (held at its ends outside it), \u{3b1}_t up to {:.1}\u{b0}",
            d[0], d[1], r.aero_alpha_t_max_deg
        ),
        None => format!(
            "no Mach interval, \u{3b1}_t up to {:.1}\u{b0}",
            r.aero_alpha_t_max_deg
        ),
    };
    let mut rows = vec![
        ("aerodynamic source", r.aero_source.clone()),
        ("its data", data),
        ("atmosphere", r.atmosphere.clone()),
        (
            "vehicle",
            format!(
                "m = {:.1} kg, D = {:.3} m, I_x = {:.1} kg m\u{b2}, I_y = {:.1} kg m\u{b2}, \
                 mD\u{b2}/2I_y = {:.2}{}",
                v.mass_kg,
                v.diameter_m,
                v.ixx_kg_m2,
                v.iyy_kg_m2,
                v.inertia_factor(),
                num(v.xcg_m, |x| format!(", CG {x:.3} m from the nose")).replace('\u{2014}', "")
            ),
        ),
        (
            "entry",
            format!(
                "h = {:.1} km, V = {:.0} m/s (Mach {}), \u{3b3} = {:.2}\u{b0}, \u{3b1}_t = \
                 {:.2}\u{b0}; q, r, p = {:.1}, {:.1}, {:.1} deg/s",
                e.altitude_m / 1000.0,
                e.speed_m_s,
                num(entry_mach, |m| format!("{m:.2}")),
                e.flight_path_deg,
                e.alpha_t_deg,
                e.pitch_rate_deg_s,
                e.yaw_rate_deg_s,
                e.spin_rate_deg_s
            ),
        ),
        (
            "stop",
            format!(
                "{}: t = {:.1} s, h = {:.2} km, Mach {:.2}; range flown {} km",
                s.condition,
                s.t_s,
                s.altitude_m / 1000.0,
                s.mach,
                num(range_km, |x| format!("{x:.1}"))
            ),
        ),
        (
            "6-DoF",
            format!(
                "{} steps, {} peaks of {}; adiabatic from {}",
                pts.len(),
                r.peaks.len(),
                if r.alpha_eq_deg.is_some() {
                    "|\u{3b1}_t \u{2212} \u{3b1}_eq| (the amplitude about the trim)"
                } else {
                    "\u{3b1}_t"
                },
                num(r.adiabatic_from_t_s, |t| format!("t = {t:.1} s")).replace('\u{2014}', "never")
            ),
        ),
    ];
    if let Some(eq) = r.alpha_eq_deg {
        rows.push((
            "trim",
            format!(
                "the source's stable trim \u{3b1}_eq = {eq:.2}\u{b0} followed along the flight ({} at the stop); amplitudes are |\u{3b1}_t \u{2212} \u{3b1}_eq|",
                num(s.alpha_eq_deg, |a| format!("{a:.2}\u{b0}"))
            ),
        ));
    }
    rows.push((
        "samples",
        if r.samples == 0 {
            format!("none (the nominal flight only), seed {}", r.seed)
        } else {
            format!(
                "{} sampled flights of the terms' covariance, seed {}; {} reached the stop with a peak",
                r.samples,
                r.seed,
                s.samples.map_or("none".into(), |n| n.to_string())
            )
        },
    ));
    rows.push(("tool", r.tool.clone()));
    rows
}

/// A similarity parameter to 4 significant digits (scientific from 10⁵).
fn param(v: f64) -> String {
    if !v.is_finite() {
        return "\u{2014}".into();
    }
    if v.abs() >= 1e5 || (v != 0.0 && v.abs() < 1e-3) {
        return format!("{v:.3e}");
    }
    let s = super::kit::format::significant(v, 4, "");
    s.trim_end().to_string()
}

/// The similarity parameters as cells: Re, I/(ρSD³), ωD/2V, mD²/2I.
fn param_cells(s: &Similarity) -> [Cell; 4] {
    [
        param(s.reynolds).into(),
        param(s.inertia_parameter).into(),
        num(s.reduced_frequency, param).into(),
        param(s.mass_inertia_factor).into(),
    ]
}

/// The flight/range ratios, `*` beyond the match factor.
fn ratio_cells(f: &Similarity, g: &Similarity) -> [Cell; 4] {
    let cell = |a: Option<f64>, b: Option<f64>, k: f64| -> Cell {
        match (a, b) {
            (Some(a), Some(b)) if a.is_finite() && b.is_finite() && b != 0.0 => {
                let q = a / b;
                let off = (q.max(1.0 / q)) > k || q <= 0.0;
                Cell::marked(format!("{q:.3}"), if off { "*" } else { "" })
            }
            _ => "\u{2014}".into(),
        }
    };
    [
        cell(Some(f.reynolds), Some(g.reynolds), REYNOLDS_FACTOR),
        cell(
            Some(f.inertia_parameter),
            Some(g.inertia_parameter),
            MATCH_FACTOR,
        ),
        cell(f.reduced_frequency, g.reduced_frequency, MATCH_FACTOR),
        cell(
            Some(f.mass_inertia_factor),
            Some(g.mass_inertia_factor),
            MATCH_FACTOR,
        ),
    ]
}

/// What a mismatched parameter means for the range's reproduction of the flight.
fn meaning(name: &str) -> &'static str {
    if name.starts_with("Reynolds") {
        "the Reynolds number: the boundary layer and the wake differ; the static coefficients of \
         a blunt body change little within a decade, but the dynamic ones (wake-driven) may"
    } else if name.starts_with("inertia parameter") {
        "the inertia parameter I/(\u{3c1}SD\u{b3}): the body's inertia against the air's differs, \
         so it flies another number of calibres per pitch cycle and its amplitude changes at \
         another rate per cycle than in the range; the coefficients still apply, but the range's \
         motion is not a replica of the flight's"
    } else if name.starts_with("reduced frequency") {
        "the reduced frequency \u{3c9}D/2V: the pitch rate's scale in the damping term differs; \
         a damping that depends on the frequency (the wake's lag) is measured in the range at \
         another \u{3c9}D/2V than the flight's"
    } else if name.starts_with("mD") {
        "mD\u{b2}/2I: C_mqs weighs differently against C_L\u{3b1} and C_D in \u{3be}, so growth \
         rates and limit cycles differ from the range's with the same coefficients (the flight's \
         envelope is computed here with the vehicle's own factor)"
    } else {
        "a similarity parameter differs"
    }
}

fn similitude_section(doc: &mut Document, r: &FlightResult) {
    doc.heading("Similitude: the range shots against the flight");
    if r.similitude.is_empty() {
        doc.paragraph(
            "No range shots behind the aerodynamics (inline terms): no similitude table.",
            BODY,
            true,
        );
        return;
    }
    doc.paragraph(
        "For the range to reproduce the flight's angular motion, besides the Mach number, the \
         Reynolds number Re = \u{3c1}VD/\u{3bc}, the inertia parameter I_y/(\u{3c1}SD\u{b3}), the \
         reduced frequency (Strouhal number) \u{3c9}D/2V and the mass-inertia factor \
         mD\u{b2}/2I_y must match (ballistic-range course notes; Schoenenberger & Queen, \
         RTO-MP-AVT-152, 2008, \u{a7}2). Each shot at its mean Mach number, beside the flight \
         at the same Mach (the first time it slows through it).",
        BODY,
        true,
    );
    doc.space(6.0);
    let x = |f: f64| MARGIN_X + f;
    let cols = [
        Column::new("shot", x(0.0), Align::Left),
        Column::new("Mach", x(115.0), Align::Right),
        Column::new("", x(130.0), Align::Left),
        Column::new("Re", x(320.0), Align::Right),
        Column::new("I/(\u{3c1}SD\u{b3})", x(420.0), Align::Right),
        Column::new("\u{3c9}D/2V", x(520.0), Align::Right),
        Column::new("mD\u{b2}/2I", x(605.0), Align::Right),
        Column::new("flight h (km)", x(700.0), Align::Right),
        Column::new("mismatched", x(715.0), Align::Left),
    ];
    let mut rows: Vec<Vec<Cell>> = vec![];
    for s in &r.similitude {
        let [a, b, c, d] = param_cells(&s.range);
        rows.push(vec![
            s.shot.as_str().into(),
            num(Some(s.mach), |m| format!("{m:.3}")).into(),
            "range".into(),
            a,
            b,
            c,
            d,
            "".into(),
            "".into(),
        ]);
        match &s.flight {
            Some(f) => {
                let [a, b, c, d] = param_cells(f);
                rows.push(vec![
                    "".into(),
                    "".into(),
                    "flight".into(),
                    a,
                    b,
                    c,
                    d,
                    num(s.flight_altitude_m, |h| format!("{:.2}", h / 1000.0)).into(),
                    "".into(),
                ]);
                let [a, b, c, d] = ratio_cells(f, &s.range);
                rows.push(vec![
                    "".into(),
                    "".into(),
                    "flight/range".into(),
                    a,
                    b,
                    c,
                    d,
                    "".into(),
                    if s.mismatched.is_empty() {
                        "none".into()
                    } else {
                        s.mismatched.join(", ").into()
                    },
                ]);
            }
            None => rows.push(vec![
                "".into(),
                "".into(),
                "flight".into(),
                "\u{2014}".into(),
                "\u{2014}".into(),
                "\u{2014}".into(),
                "\u{2014}".into(),
                "\u{2014}".into(),
                format!("the flight does not pass Mach {:.2}", s.mach).into(),
            ]),
        }
    }
    doc.table(&cols, &rows, SMALL);
    doc.space(6.0);
    for (i, p) in similitude_caption(&r.similitude).iter().enumerate() {
        if i > 0 {
            doc.space(4.0);
        }
        doc.paragraph(p, BODY, false);
    }
}

/// The table's caption as paragraphs: what the table is, then each mismatched parameter with the
/// shots where it is and what it means, then what follows.
fn similitude_caption(rows: &[SimilitudeRow]) -> Vec<String> {
    let mut out = vec![format!(
        "Table 1. Similarity parameters of the range shots and of the flight at the same Mach \
         number, and their ratio; * marks a ratio beyond {MATCH_FACTOR} either way \
         ({REYNOLDS_FACTOR} for the Reynolds number, which a range rarely matches)."
    )];
    let mut names: Vec<&str> = vec![];
    for r in rows {
        for m in &r.mismatched {
            if !names.contains(&m.as_str()) {
                names.push(m);
            }
        }
    }
    let missing: Vec<&str> = rows
        .iter()
        .filter(|r| r.flight.is_none())
        .map(|r| r.shot.as_str())
        .collect();
    if names.is_empty() {
        out.push(format!(
            "Every parameter compared matches within these factors{}: as far as these criteria \
             say, the range reproduces the flight's motion.",
            if missing.is_empty() {
                ""
            } else {
                " (where the flight passes the shots' Mach numbers)"
            }
        ));
    } else {
        for n in &names {
            let shots: Vec<&str> = rows
                .iter()
                .filter(|r| r.mismatched.iter().any(|m| m == n))
                .map(|r| r.shot.as_str())
                .collect();
            out.push(format!(
                "\u{2022} Mismatched ({}): {}.",
                shots.join(", "),
                meaning(n)
            ));
        }
        out.push(
            "The range data give the coefficients; with these parameters mismatched, the \
             amplitude history seen in the range is not the flight's, which comes here from the \
             6-DoF and the energy method with the vehicle's own parameters, not from the range's \
             motion."
                .into(),
        );
    }
    if !missing.is_empty() {
        out.push(format!(
            "The flight does not pass the mean Mach number of {}: no comparison there.",
            missing.join(", ")
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_ticks_stay_inside_and_within_the_count() {
        let t = log_ticks(1.4, 33.0, 9, false);
        assert!(t.len() <= 9 && t.len() >= 4, "{t:?}");
        assert!(t.iter().all(|v| (1.4..=33.0).contains(v)));
        assert!(log_ticks(-1.0, 3.0, 9, false).is_empty());
        assert!(log_ticks(1.0, 1e9, 3, false).len() <= 3);
    }

    #[test]
    fn reversed_axis_puts_large_values_left() {
        let a = Reversed::padded(1.5, 30.0, true, 0.0, 0.0);
        assert_eq!(a.map(&30.0, (0, 1000)), 0);
        assert_eq!(a.map(&1.5, (0, 1000)), 1000);
        assert!(a.map(&f64::NAN, (0, 1000)).abs() <= 5000);
        assert!((a.at(a.frac(7.0)) - 7.0).abs() < 1e-9);
        let bad = Reversed::padded(f64::NAN, 2.0, true, 0.1, 0.1);
        assert_eq!((bad.lo, bad.hi), (0.0, 1.0));
    }

    #[test]
    fn clipping_interpolates_at_the_edges() {
        let pts = [[3.0, 0.0], [2.0, 1.0], [1.0, 2.0], [0.0, 3.0]];
        let runs = clip_x(&pts, 0.5, 2.5);
        assert_eq!(runs.len(), 1);
        assert_eq!(runs[0].first(), Some(&[2.5, 0.5]));
        assert_eq!(runs[0].last(), Some(&[0.5, 2.5]));
        assert!(clip_x(&pts, 5.0, 6.0).is_empty());
        assert!(clip_x::<2>(&[], 0.0, 1.0).is_empty());
    }

    #[test]
    fn decimation_keeps_the_extremes() {
        let run: Vec<[f64; 2]> = (0..20_000)
            .map(|i| {
                let m = 30.0 - 28.0 * i as f64 / 20_000.0;
                [m, (i as f64 * 0.3).sin().abs() * 10.0]
            })
            .collect();
        let axis = Reversed::padded(2.0, 30.0, true, 0.0, 0.0);
        let d = decimate(&run, &axis, 500);
        assert!(d.len() <= 3 * 500 + 2);
        let max = |v: &[[f64; 2]]| v.iter().map(|p| p[1]).fold(0.0, f64::max);
        assert_eq!(max(&d), max(&run));
        assert_eq!(d.last(), run.last());
    }

    /// A result with nothing in it, or with NaN wherever a number can be.
    fn degenerate(nan: bool, points: usize) -> FlightResult {
        use crate::flight::result::{PeakRow, StopResult};
        use crate::flight::{Entry, Trajectory, Vehicle};
        let v = if nan { f64::NAN } else { 0.0 };
        let point = |i: usize| TrajectoryPoint {
            t_s: i as f64,
            altitude_m: if nan && i.is_multiple_of(2) {
                f64::NAN
            } else {
                1e5 - i as f64
            },
            speed_m_s: 5000.0 - i as f64,
            mach: if nan && i.is_multiple_of(3) {
                f64::NAN
            } else {
                20.0 - i as f64 * 0.01
            },
            dynamic_pressure_pa: v,
            alpha_t_deg: if nan { f64::INFINITY } else { 1.0 },
            flight_path_deg: -10.0,
            density_kg_m3: v,
            range_m: v,
            gravity_along_m_s2: v,
            dln_rho_dt: v,
            speed_of_sound_m_s: 300.0,
            viscosity_pa_s: 1e-5,
            alpha_eq_deg: nan.then_some(f64::NAN),
        };
        let pts: Vec<TrajectoryPoint> = (0..points).map(point).collect();
        FlightResult {
            tool: "rangefit test".into(),
            name: "a/b:c".into(),
            aero_source: "inline terms".into(),
            aero_mach_range: if nan {
                [f64::NAN, 2.0]
            } else {
                [0.0, f64::INFINITY]
            },
            aero_alpha_t_max_deg: v,
            alpha_eq_deg: nan.then_some(v),
            atmosphere: String::new(),
            vehicle: Vehicle {
                mass_kg: v,
                diameter_m: v,
                ixx_kg_m2: v,
                iyy_kg_m2: v,
                xcg_m: None,
            },
            entry: Entry {
                altitude_m: v,
                speed_m_s: v,
                flight_path_deg: v,
                alpha_t_deg: v,
                pitch_rate_deg_s: v,
                yaw_rate_deg_s: v,
                spin_rate_deg_s: v,
            },
            samples: if nan { 100 } else { 0 },
            seed: 0,
            trajectory: pts.clone(),
            peaks: if nan {
                vec![PeakRow {
                    t_s: v,
                    mach: v,
                    alpha_t_deg: v,
                    alpha_eq_deg: nan.then_some(v),
                    about_trim_deg: nan.then_some(v),
                }]
            } else {
                vec![]
            },
            adiabatic_from_t_s: None,
            envelope: vec![],
            sampled_band: vec![],
            stop: StopResult {
                condition: String::new(),
                t_s: v,
                mach: v,
                altitude_m: v,
                amplitude_deg: nan.then_some(v),
                alpha_eq_deg: nan.then_some(v),
                amplitude_mach: nan.then_some(v),
                envelope_deg: None,
                delta_p05_deg: None,
                delta_p95_deg: None,
                median: nan.then_some(v),
                p05: nan.then_some(v),
                p95: nan.then_some(v),
                samples: nan.then_some(0),
            },
            similitude: vec![],
            range_shots: vec![],
            warnings: vec![String::new()],
            full: Trajectory {
                points: pts,
                peaks: vec![],
                troughs: vec![],
            },
        }
    }

    #[test]
    fn degenerate_results_draw_without_panic() {
        for (nan, n) in [
            (false, 0),
            (false, 1),
            (true, 0),
            (true, 1),
            (true, 50),
            (false, 50),
        ] {
            let r = degenerate(nan, n);
            for fig in FlightFigure::ALL {
                super::super::kit::render_rgb(&fig, &r)
                    .unwrap_or_else(|e| panic!("{fig:?} nan {nan} points {n}: {e}"));
                assert!(!fig.caption(&r).is_empty());
            }
            let pages = pdf_pages(&r).unwrap_or_else(|e| panic!("pdf nan {nan} points {n}: {e}"));
            assert!(pages.len() >= 3);
        }
    }
}
