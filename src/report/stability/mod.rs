//! The stability figures (issue 13): effective damping vs amplitude per Mach with 1σ bands and
//! external comparison points, the dynamic-stability indicator ξ vs amplitude with its zero
//! crossings (limit cycles), and the limit-cycle amplitude vs Mach with a ±1σ band; plus the
//! predicted amplitude envelope of a shot for the α_t figure.
//!
//! Solid where the data reached (amplitude ≤ the largest measured α_t, Mach within the stations'
//! range), dashed beyond (extrapolation). Same palette and fonts as the shot report
//! ([`super::style`]).

use super::data::ReportData;
use super::kit::axes::{extent, padded, panel, Area, Backend, DrawError, Drawn};
use super::kit::{Figure, Placement};
use super::style::{self, bold, fill, font, stroke};
use crate::analysis::stability::compare::CompareRow;
use crate::analysis::stability::result::StabilitySource;
use crate::analysis::stability::{StabilityModel, StabilityResult};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::RGBColor;

pub mod output;
pub use output::{
    campaign_stability_sections, shot_stability_section, stability_section, write_stability,
    StabilityFiles,
};

/// Curve colours, one per Mach number (Okabe–Ito order, then repeated).
pub const MACH_COLOURS: [RGBColor; 7] = [
    style::FIT,
    style::ENVELOPE,
    style::SECONDARY,
    style::FLAGGED,
    style::REJECTED,
    RGBColor(86, 180, 233),
    style::MEASURED,
];
/// Points per curve.
pub const CURVE_POINTS: usize = 181;
/// Mach points of the limit-cycle curve.
pub const LIMIT_CYCLE_MACH_POINTS: usize = 81;
/// PNG size, px.
pub const SIZE_PX: (u32, u32) = (1200, 800);

/// A band colour: `c` mixed 20 % with white (opaque, see [`super::style`]).
fn tint(c: RGBColor) -> RGBColor {
    let m = |v: u8| (255.0 + (f64::from(v) - 255.0) * 0.2).round() as u8;
    RGBColor(m(c.0), m(c.1), m(c.2))
}

fn colour(i: usize) -> RGBColor {
    MACH_COLOURS[i % MACH_COLOURS.len()]
}

/// The stability figures.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StabilityFigure {
    /// C_mqs,eff vs amplitude.
    Damping,
    /// ξ vs amplitude.
    Xi,
    /// Limit-cycle amplitude vs Mach.
    LimitCycles,
}

impl StabilityFigure {
    /// All, in report order.
    pub const ALL: [StabilityFigure; 3] = [
        StabilityFigure::Damping,
        StabilityFigure::Xi,
        StabilityFigure::LimitCycles,
    ];

    /// File-name part: `<id>-stability-<slug>.png`.
    pub fn slug(self) -> &'static str {
        match self {
            StabilityFigure::Damping => "damping",
            StabilityFigure::Xi => "xi",
            StabilityFigure::LimitCycles => "limit-cycles",
        }
    }

    /// Title.
    pub fn title(self) -> &'static str {
        match self {
            StabilityFigure::Damping => "Effective pitch damping vs oscillation amplitude",
            StabilityFigure::Xi => "Dynamic-stability indicator \u{3be} vs amplitude",
            StabilityFigure::LimitCycles => "Limit-cycle amplitude vs Mach number",
        }
    }

    /// Caption for a PDF page.
    pub fn caption(self, d: &StabilityData) -> String {
        let ext = format!(
            "Solid within the data (amplitude \u{2264} {:.1}\u{b0}, the largest measured \u{3b1}_t; \
             Mach {:.2}\u{2013}{:.2}), dashed beyond.",
            d.source.alpha_t_range_deg[1], d.source.mach_range[0], d.source.mach_range[1]
        );
        match self {
            StabilityFigure::Damping => format!(
                "Planar effective damping C_mqs,eff(A, M) = \u{27e8}C_mqs(A|sin\u{3c6}|) \
                 cos\u{b2}\u{3c6}\u{27e9}/\u{27e8}cos\u{b2}\u{3c6}\u{27e9} of {} with its \
                 delta-method 1\u{3c3} band, one curve per Mach number; {}{}",
                d.source.name,
                ext,
                if d.compare.is_empty() {
                    String::new()
                } else {
                    " Squares: the compared table (forced oscillation / CFD), coloured by the \
                     nearest Mach curve."
                        .into()
                }
            ),
            StabilityFigure::Xi => format!(
                "\u{3be} = C_D \u{2212} C_L\u{3b1} + (mD\u{b2}/2I_y) C_mqs,eff, with 1\u{3c3} band: \
                 \u{3be} > 0 the amplitude grows (\u{3bb} = \u{3c1}S\u{3be}/4m = {:.3e} \u{3be} \
                 per m). Zero crossings are limit cycles: filled circle stable (\u{2202}\u{3be}/\
                 \u{2202}A < 0), open circle unstable. {}",
                d.result.growth_factor_per_m, ext
            ),
            StabilityFigure::LimitCycles => format!(
                "Amplitudes A* with \u{3be}(A*, M) = 0 and their implicit-function \u{b1}1\u{3c3} \
                 band; blue stable, vermillion unstable. {}",
                ext
            ),
        }
    }
}

/// The stability figures are figures of the presentation kit: PNG, PDF page and caption are
/// handled as for every other figure.
impl<'a> Figure<StabilityData<'a>> for StabilityFigure {
    fn slug(&self) -> &'static str {
        StabilityFigure::slug(*self)
    }
    fn title(&self) -> &'static str {
        StabilityFigure::title(*self)
    }
    fn caption(&self, d: &StabilityData<'a>) -> String {
        StabilityFigure::caption(*self, d)
    }
    fn size_px(&self, _: &StabilityData<'a>) -> (u32, u32) {
        SIZE_PX
    }
    fn placement(&self) -> Placement {
        Placement::Direct { keep_aspect: true }
    }
    fn draw_content<DB: Backend>(&self, d: &StabilityData<'a>, area: &Area<DB>) -> Drawn {
        let title = StabilityFigure::title(*self);
        match self {
            StabilityFigure::Damping => amplitude_figure(d, area, title, false),
            StabilityFigure::Xi => amplitude_figure(d, area, title, true),
            StabilityFigure::LimitCycles => limit_cycle_figure(d, area, title),
        }
    }
}

/// What the stability figures draw.
#[derive(Debug, Clone)]
pub struct StabilityData<'a> {
    /// The fit seen by the analysis.
    pub source: &'a StabilitySource,
    /// The tabulated result.
    pub result: &'a StabilityResult,
    /// A compared table (may be empty).
    pub compare: &'a [CompareRow],
}

impl StabilityData<'_> {
    /// Largest amplitude drawn, deg: beyond the table, the limit cycles and the compared points.
    pub fn amplitude_max_deg(&self) -> f64 {
        let m = self
            .result
            .amplitudes_deg
            .iter()
            .copied()
            .chain(self.result.limit_cycles.iter().map(|l| l.amplitude_deg))
            .chain(self.compare.iter().map(|c| c.amplitude_deg))
            .chain([self.source.alpha_t_range_deg[1]])
            .fold(5.0, f64::max);
        (m * 1.15).min(90.0)
    }
}

/// A one-row legend under the title; returns the area below.
fn strip<DB: DrawingBackend>(
    area: &Area<DB>,
    title: &str,
    keys: &[(RGBColor, String, bool)],
) -> Result<Area<DB>, DrawError> {
    area.draw(&Text::new(
        title.to_string(),
        (18, 12),
        bold(style::TITLE_PX)
            .color(&style::INK)
            .pos(Pos::new(HPos::Left, VPos::Top)),
    ))?;
    let (w, _) = area.dim_in_pixel();
    let lf: TextStyle = font(style::TICK_PX).into();
    let (mut x, mut y) = (18i32, 66i32);
    for (c, label, square) in keys {
        let (tw, _) = area.estimate_text_size(label, &lf)?;
        let wd = 44 + tw as i32 + 24;
        if x + wd > w as i32 - 18 && x > 18 {
            x = 18;
            y += 30;
        }
        if *square {
            area.draw(&Rectangle::new(
                [(x + 12, y - 6), (x + 24, y + 6)],
                fill(*c),
            ))?;
        } else {
            area.draw(&PathElement::new(
                vec![(x, y), (x + 36, y)],
                stroke(*c, style::CURVE_W + 1),
            ))?;
        }
        area.draw(&Text::new(
            label.clone(),
            (x + 44, y),
            font(style::TICK_PX)
                .color(&style::INK)
                .pos(Pos::new(HPos::Left, VPos::Center)),
        ))?;
        x += wd;
    }
    Ok(area.split_vertically(y + 22).1)
}

/// One Mach number's curve: `(mach, [(amplitude deg, value, σ)])`.
type MachCurve = (f64, Vec<(f64, f64, f64)>);

/// Effective damping (`xi = false`) or ξ (`xi = true`) vs amplitude, one curve per Mach.
fn amplitude_figure<DB: DrawingBackend>(
    d: &StabilityData,
    area: &Area<DB>,
    title: &str,
    xi: bool,
) -> Result<(), DrawError>
where
    DB::ErrorType: 'static,
{
    let m: &StabilityModel = &d.source.model;
    let a_max = d.amplitude_max_deg();
    let grid: Vec<f64> = (0..CURVE_POINTS)
        .map(|i| a_max * i as f64 / (CURVE_POINTS - 1) as f64)
        .collect();
    let curves: Vec<MachCurve> = d
        .result
        .machs
        .iter()
        .map(|&mach| {
            let pts = grid
                .iter()
                .map(|&a| {
                    let e = if xi {
                        m.xi(a.to_radians(), mach)
                    } else {
                        m.cmqs_planar(a.to_radians(), mach)
                    };
                    (a, e.value, e.sigma.unwrap_or(0.0))
                })
                .collect();
            (mach, pts)
        })
        .collect();
    let mut keys: Vec<(RGBColor, String, bool)> = curves
        .iter()
        .enumerate()
        .map(|(i, (mach, _))| (colour(i), format!("M = {mach:.2}"), false))
        .collect();
    let compare = !xi && !d.compare.is_empty();
    if compare {
        keys.push((style::MEASURED, "compared table".into(), true));
    }
    let body = strip(area, title, &keys)?;
    let mut ys: Vec<f64> = curves
        .iter()
        .flat_map(|(_, p)| p.iter().flat_map(|&(_, v, s)| [v - s, v + s]))
        .collect();
    if compare {
        ys.extend(d.compare.iter().flat_map(|c| {
            let s = c.cmqs_sigma.unwrap_or(0.0);
            [c.cmqs - s, c.cmqs + s]
        }));
    }
    if xi {
        ys.push(0.0);
    }
    let yr = padded(extent(ys), 0.08);
    let y_label = if xi { "\u{3be}" } else { "C_mqs,eff" };
    let mut chart = panel(
        &body,
        "",
        0.0..a_max,
        yr.clone(),
        "oscillation amplitude A (deg)",
        y_label,
    )?;
    for (i, (_, p)) in curves.iter().enumerate() {
        let mut band: Vec<(f64, f64)> = p.iter().map(|&(a, v, s)| (a, v + s)).collect();
        band.extend(p.iter().rev().map(|&(a, v, s)| (a, v - s)));
        chart.draw_series(std::iter::once(Polygon::new(band, fill(tint(colour(i))))))?;
    }
    chart.draw_series(LineSeries::new(
        [(0.0, 0.0), (a_max, 0.0)],
        stroke(style::INK, 1),
    ))?;
    for (i, (mach, p)) in curves.iter().enumerate() {
        let c = colour(i);
        let inside: Vec<(f64, f64)> = p
            .iter()
            .filter(|q| !d.source.extrapolated(q.0, *mach))
            .map(|q| (q.0, q.1))
            .collect();
        let outside: Vec<(f64, f64)> = p
            .iter()
            .filter(|q| d.source.extrapolated(q.0, *mach) || q.0 >= d.source.alpha_t_range_deg[1])
            .map(|q| (q.0, q.1))
            .collect();
        if outside.len() >= 2 {
            chart.draw_series(DashedLineSeries::new(
                outside,
                10,
                7,
                stroke(c, style::CURVE_W),
            ))?;
        }
        if inside.len() >= 2 {
            chart.draw_series(LineSeries::new(inside, stroke(c, style::CURVE_W + 1)))?;
        }
    }
    if xi {
        for lc in &d.result.limit_cycles {
            let Some(i) = d.result.machs.iter().position(|m| *m == lc.mach) else {
                continue;
            };
            let c = colour(i);
            let p = (lc.amplitude_deg, 0.0);
            if lc.stable {
                chart.draw_series(std::iter::once(Circle::new(p, 8, fill(c))))?;
            } else {
                chart.draw_series(std::iter::once(Circle::new(p, 8, stroke(c, 3))))?;
            }
        }
    }
    if compare {
        for r in d.compare {
            let i = d
                .result
                .machs
                .iter()
                .enumerate()
                .min_by(|a, b| (a.1 - r.mach).abs().total_cmp(&(b.1 - r.mach).abs()))
                .map_or(0, |(i, _)| i);
            let c = colour(i);
            if let Some(s) = r.cmqs_sigma {
                chart.draw_series(std::iter::once(PathElement::new(
                    vec![(r.amplitude_deg, r.cmqs - s), (r.amplitude_deg, r.cmqs + s)],
                    stroke(style::SIGMA_BAR, 2),
                )))?;
            }
            chart.draw_series(std::iter::once(
                EmptyElement::at((r.amplitude_deg, r.cmqs))
                    + Rectangle::new([(-7, -7), (7, 7)], fill(c))
                    + Rectangle::new([(-7, -7), (7, 7)], stroke(style::INK, 1)),
            ))?;
        }
    }
    Ok(())
}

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

fn limit_cycle_figure<DB: DrawingBackend>(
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
        (tint(style::FIT), "\u{b1}1\u{3c3}".to_string(), true),
    ];
    let body = strip(area, title, &keys)?;
    let machs: Vec<f64> = pts
        .iter()
        .map(|p| p.0)
        .chain(d.result.machs.iter().copied())
        .collect();
    let xr = padded(extent(machs), 0.03);
    let yr = 0.0..extent(
        pts.iter()
            .map(|p| p.1 + p.2)
            .chain([d.source.alpha_t_range_deg[1]]),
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
            (xr.start, d.source.alpha_t_range_deg[1]),
            (xr.end, d.source.alpha_t_range_deg[1]),
        ],
        6,
        6,
        stroke(style::MUTED, 1),
    ))?;
    chart.draw_series(std::iter::once(Text::new(
        "largest measured \u{3b1}_t",
        (
            xr.start + 0.01 * (xr.end - xr.start),
            d.source.alpha_t_range_deg[1],
        ),
        font(style::NOTE_PX)
            .color(&style::MUTED)
            .pos(Pos::new(HPos::Left, VPos::Bottom)),
    )))?;
    if pts.is_empty() {
        chart.draw_series(std::iter::once(Text::new(
            "no limit cycle in (0, 90\u{b0}) over this Mach range",
            (0.5 * (xr.start + xr.end), 0.5 * (yr.start + yr.end)),
            font(style::LABEL_PX)
                .color(&style::MUTED)
                .pos(Pos::new(HPos::Center, VPos::Center)),
        )))?;
        return Ok(());
    }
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
    for lc in &d.result.limit_cycles {
        let c = if lc.stable {
            style::FIT
        } else {
            style::FLAGGED
        };
        let s = lc.sigma_deg.unwrap_or(0.0);
        chart.draw_series(std::iter::once(PathElement::new(
            vec![
                (lc.mach, lc.amplitude_deg - s),
                (lc.mach, lc.amplitude_deg + s),
            ],
            stroke(c, 2),
        )))?;
    }
    Ok(())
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

/// The envelope predicted by `dA/ds = λ(A, M(s)) A` along a shot's fitted flight from its first
/// fitted α_t peak: `(x_m, mach, amplitude_deg)` per dense sample (`None` without a peak).
pub fn predicted_envelope(d: &ReportData) -> Option<Vec<(f64, f64, f64)>> {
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

/// Largest limit-cycle amplitude + σ of the sources, deg (for the axis range), if any.
pub fn limit_cycle_top_deg(groups: &[StabilitySource]) -> Option<f64> {
    extent(
        groups
            .iter()
            .flat_map(|g| limit_cycle_points(g, 21))
            .filter(|p| p.3)
            .map(|p| (p.1 + p.2).min(90.0)),
    )
    .map(|e| e.1)
}

/// The campaign amplitude-growth overlay (vs Mach): each group's stable limit-cycle amplitude with
/// a ±1σ band (dashed where extrapolated), and each shot's predicted envelope (dashed, in the
/// shot's colour from `colours`).
pub fn campaign_amplitude_overlay<DB: DrawingBackend>(
    chart: &mut Chart2d<'_, DB>,
    shots: &[ReportData],
    colours: &[RGBColor],
    groups: &[StabilitySource],
    y_max_deg: f64,
) -> Result<(), DrawError>
where
    DB::ErrorType: 'static,
{
    let stable: Vec<Vec<(f64, f64, f64, bool)>> = groups
        .iter()
        .map(|g| {
            limit_cycle_points(g, LIMIT_CYCLE_MACH_POINTS)
                .into_iter()
                .filter(|p| p.3)
                .collect()
        })
        .collect();
    // All bands first, then every line and label on top of them.
    for pts in &stable {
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
    for (g, pts) in groups.iter().zip(&stable) {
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
    for (i, s) in shots.iter().enumerate() {
        let Some(p) = predicted_envelope(s) else {
            continue;
        };
        let c = colours.get(i).copied().unwrap_or(style::MEASURED);
        chart.draw_series(DashedLineSeries::new(
            p.into_iter()
                .map(|(_, m, a)| (m, a))
                .filter(|q| q.1 <= y_max_deg),
            8,
            6,
            stroke(c, 1),
        ))?;
    }
    Ok(())
}
