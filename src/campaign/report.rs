//! The campaign report: PNG figures and a PDF, drawn with the shot report's palette, fonts and
//! PDF assembly ([`crate::report::style`], [`crate::report::pages`], [`crate::report::pdf`]).
//!
//! [`write_campaign_report`] writes into the output folder:
//!
//! - `campaign-coefficients.png`: every aerodynamic term against Mach number — for each
//!   coefficient and α_t power `a`, the fit's `Σ_b c_(a,b) (M̄ − M_ref)^b` at its mean Mach `M̄`
//!   with the delta-method 1σ; single-shot fits as blue circles, group fits as black squares at the
//!   group's mean Mach with a horizontal bar for the group's Mach span (hollow: an explicit group;
//!   filled: a Mach-bin group);
//! - `campaign-amplitude.png`: the amplitude-growth figure — α_t against Mach for every shot on one
//!   plot (measured attitude with the fitted velocity as points, the fitted flight as curves), and
//!   the amplitude envelope (per-cycle peaks of the fitted α_t) against Mach, as in the published
//!   ballistic-range figures of the Mars Science Laboratory capsule (Schoenenberger, Yates & Hathaway,
//!   "Dynamic stability testing of the Mars Science Laboratory entry capsule", AIAA 2009-3917);
//! - `campaign-report.pdf`: a summary of the shots and groups, the group terms against the best
//!   single-shot σ, both figures as vector pages, and the aerodynamic database as tables
//!   ([`super::database`]).

use super::database::{sources, AeroDatabase, FitSource, SourceKind, COEFFICIENTS};
use super::run::{CampaignRun, GroupOrigin, Outcome};
use crate::physics::Coefficient;
use crate::report::figures::{extent, padded, panel};
use crate::report::figures::{Area, DrawError};
use crate::report::pages::{
    self, format_estimate, format_number, Align, Cell, Column, Document, MARGIN_X, PAGE_H, PAGE_W,
};
use crate::report::style::{self, bold, fill, font, stroke};
use crate::report::{pdf, utc_now, ReportData, ReportError};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::{Path, PathBuf};

type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// A figure of the campaign report.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CampaignFigure {
    /// Aerodynamic terms against Mach number.
    Coefficients,
    /// α_t and its envelope against Mach number, all shots.
    Amplitude,
}

impl CampaignFigure {
    /// Both figures, in report order.
    pub const ALL: [CampaignFigure; 2] = [CampaignFigure::Coefficients, CampaignFigure::Amplitude];

    /// File-name part.
    pub fn slug(self) -> &'static str {
        match self {
            CampaignFigure::Coefficients => "coefficients",
            CampaignFigure::Amplitude => "amplitude",
        }
    }

    /// Title.
    pub fn title(self) -> &'static str {
        match self {
            CampaignFigure::Coefficients => "Aerodynamic terms against Mach number",
            CampaignFigure::Amplitude => "Amplitude growth: \u{3b1}_t against Mach number",
        }
    }

    /// PNG size, px.
    pub fn size_px(self, d: &CampaignData) -> (u32, u32) {
        match self {
            CampaignFigure::Coefficients => {
                let rows = d.terms.len().div_ceil(2).max(1) as u32;
                (1400, 200 + 330 * rows)
            }
            CampaignFigure::Amplitude => (1400, 1450),
        }
    }

    /// Caption.
    pub fn caption(self, d: &CampaignData) -> String {
        match self {
            CampaignFigure::Coefficients => format!(
                "Each panel is one coefficient's α_t-power part, Σ_b c_(a,b)·(M − M_ref)^b, \
                 evaluated at the fit's mean Mach number (M_ref = {}), with the delta-method \
                 1σ from the term σ's and correlations (single fits: covariance scaled by their \
                 reduced χ²). Blue circles: single-shot fits ({} converged). Black squares: group \
                 (multiple) fits at the group's mean Mach, the horizontal bar spanning the group's \
                 Mach range ({} converged; hollow: explicit groups, filled: Mach-bin groups). \
                 Bars clipped at the panel edge end in a small arrowhead.",
                d.mach_ref_text(),
                d.singles(),
                d.groups()
            ),
            CampaignFigure::Amplitude => format!(
                "Top: the total angle of attack α_t of every converged shot against Mach number — \
                 points: the measured attitude with the fitted velocity; curves: the fitted flight. \
                 Bottom: the amplitude envelope, the per-cycle peaks of the fitted α_t. Each shot \
                 flies from right (high Mach) to left. {} shots.",
                d.shots.len()
            ),
        }
    }

    /// Draw into `area`.
    pub fn draw<DB: DrawingBackend>(
        self,
        d: &CampaignData,
        area: &Area<DB>,
    ) -> Result<(), DrawError>
    where
        DB::ErrorType: 'static,
    {
        area.fill(&style::PAPER)?;
        match self {
            CampaignFigure::Coefficients => coefficients(d, area, self.title()),
            CampaignFigure::Amplitude => amplitude(d, area, self.title()),
        }
    }
}

/// What the campaign report draws, computed once.
pub struct CampaignData<'a> {
    /// The run.
    pub run: &'a CampaignRun,
    /// The converged fits as coefficient sources (groups first).
    pub sources: Vec<FitSource<'a>>,
    /// Whether each source is an explicit group (same order as `sources`).
    pub explicit: Vec<bool>,
    /// The dense fitted flight and measured flow angles of each converged shot.
    pub shots: Vec<ReportData<'a>>,
    /// Shots whose fitted flight could not be simulated (id, reason).
    pub not_drawn: Vec<(String, String)>,
    /// The (coefficient, α_t power) parts any fit has, in model order.
    pub terms: Vec<(Coefficient, u32)>,
    /// The database.
    pub database: &'a AeroDatabase,
}

impl<'a> CampaignData<'a> {
    /// Gather the data of the report (simulates each converged shot's fitted flight, in parallel).
    pub fn new(run: &'a CampaignRun, database: &'a AeroDatabase) -> Self {
        use rayon::prelude::*;
        let sources = sources(run);
        let explicit = sources
            .iter()
            .map(|s| {
                s.kind == SourceKind::Group
                    && run
                        .groups
                        .iter()
                        .any(|g| g.name == s.name && g.origin == GroupOrigin::Explicit)
            })
            .collect();
        let made: Vec<Result<ReportData, (String, String)>> = run
            .shots
            .par_iter()
            .filter_map(|s| Some((s.converged_fit()?, s.shot.as_ref()?)))
            .map(|(f, s)| ReportData::new(f, s).map_err(|e| (f.shot.clone(), e.to_string())))
            .collect();
        let mut shots = Vec::new();
        let mut not_drawn = Vec::new();
        for m in made {
            match m {
                Ok(d) => shots.push(d),
                Err(e) => not_drawn.push(e),
            }
        }
        let mut terms: Vec<(Coefficient, u32)> = sources
            .iter()
            .flat_map(|s| {
                s.coefficients
                    .iter()
                    .map(|c| (c.coefficient, c.alpha_power))
            })
            .collect();
        terms.sort();
        terms.dedup();
        CampaignData {
            run,
            sources,
            explicit,
            shots,
            not_drawn,
            terms,
            database,
        }
    }

    fn singles(&self) -> usize {
        self.sources
            .iter()
            .filter(|s| s.kind == SourceKind::Single)
            .count()
    }

    fn groups(&self) -> usize {
        self.sources
            .iter()
            .filter(|s| s.kind == SourceKind::Group)
            .count()
    }

    fn mach_ref_text(&self) -> String {
        let mut v: Vec<String> = self
            .sources
            .iter()
            .map(|s| format_number(s.mach_ref))
            .collect();
        v.sort();
        v.dedup();
        if v.is_empty() {
            "not stated".into()
        } else {
            v.join(", ")
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Drawing blocks (same look as the shot report's figures)

const MARGIN: i32 = 18;
const TITLE_H: i32 = 44;
const LEGEND_ROW_H: i32 = 30;

/// A marker shape of the per-shot legend.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Marker {
    Circle,
    Triangle,
    Square,
    Cross,
}

/// A legend key.
#[derive(Debug, Clone, Copy)]
enum Key {
    /// A point with a vertical bar.
    PointBar(RGBColor),
    /// A square with both bars; hollow or filled.
    Group(bool),
    /// A line with a marker.
    LineMarker(RGBColor, Marker),
}

/// Colours of the shots on the amplitude figure: the Okabe–Ito palette (yellow darkened to read on
/// white), then black; repeated with another marker shape beyond eight shots.
const SHOT_COLOURS: [RGBColor; 8] = [
    style::FIT,
    style::ENVELOPE,
    style::SECONDARY,
    style::FLAGGED,
    style::REJECTED,
    RGBColor(86, 180, 233),
    RGBColor(180, 160, 0),
    style::MEASURED,
];
const SHOT_MARKERS: [Marker; 4] = [
    Marker::Circle,
    Marker::Triangle,
    Marker::Square,
    Marker::Cross,
];

fn shot_style(i: usize) -> (RGBColor, Marker) {
    (
        SHOT_COLOURS[i % SHOT_COLOURS.len()],
        SHOT_MARKERS[(i / SHOT_COLOURS.len()) % SHOT_MARKERS.len()],
    )
}

fn text_style(px: f64, c: &'static RGBColor, h: HPos, v: VPos) -> TextStyle<'static> {
    font(px).color(c).pos(Pos::new(h, v))
}

fn marker<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    m: Marker,
    p: (i32, i32),
    c: RGBColor,
    r: i32,
) -> Result<(), DrawError> {
    match m {
        Marker::Circle => area.draw(&Circle::new(p, r as u32, fill(c)))?,
        Marker::Triangle => area.draw(&TriangleMarker::new(p, r + 2, fill(c)))?,
        Marker::Square => area.draw(&Rectangle::new(
            [(p.0 - r, p.1 - r), (p.0 + r, p.1 + r)],
            fill(c),
        ))?,
        Marker::Cross => area.draw(&Cross::new(p, r + 1, stroke(c, 2)))?,
    }
    Ok(())
}

/// Title and legend strips; returns the area left for the panels.
fn frame<DB: DrawingBackend>(
    area: &Area<DB>,
    title: &str,
    keys: &[(Key, String)],
) -> Result<Area<DB>, DrawError> {
    let (w, _) = area.dim_in_pixel();
    area.draw(&Text::new(
        title.to_string(),
        (MARGIN, 12),
        bold(style::TITLE_PX)
            .color(&style::INK)
            .pos(Pos::new(HPos::Left, VPos::Top)),
    ))?;
    let lf: TextStyle = font(style::TICK_PX).into();
    let mut x = MARGIN;
    let mut row = 0;
    for (k, label) in keys {
        let (tw, _) = area.estimate_text_size(label, &lf)?;
        let wdt = 44 + tw as i32 + 26;
        if x + wdt > w as i32 - MARGIN && x > MARGIN {
            row += 1;
            x = MARGIN;
        }
        let yc = TITLE_H + 8 + row * LEGEND_ROW_H + LEGEND_ROW_H / 2;
        let mid = (x + 18, yc);
        match *k {
            Key::PointBar(c) => {
                area.draw(&PathElement::new(
                    vec![(mid.0, yc - 10), (mid.0, yc + 10)],
                    stroke(c, 1),
                ))?;
                area.draw(&Circle::new(mid, style::POINT_R, fill(c)))?;
            }
            Key::Group(hollow) => {
                area.draw(&PathElement::new(
                    vec![(x, yc), (x + 36, yc)],
                    stroke(style::INK, 2),
                ))?;
                area.draw(&PathElement::new(
                    vec![(mid.0, yc - 11), (mid.0, yc + 11)],
                    stroke(style::INK, 2),
                ))?;
                group_marker(area, mid, hollow)?;
            }
            Key::LineMarker(c, m) => {
                area.draw(&PathElement::new(vec![(x, yc), (x + 36, yc)], stroke(c, 2)))?;
                marker(area, m, mid, c, style::POINT_R as i32)?;
            }
        }
        area.draw(&Text::new(
            label.to_string(),
            (x + 44, yc),
            text_style(style::TICK_PX, &style::INK, HPos::Left, VPos::Center),
        ))?;
        x += wdt;
    }
    let n_rows = if keys.is_empty() { 0 } else { row + 1 };
    let top = TITLE_H + 8 + n_rows * LEGEND_ROW_H + 6;
    Ok(area.split_vertically(top).1)
}

fn group_marker<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    p: (i32, i32),
    hollow: bool,
) -> Result<(), DrawError> {
    let r = 6;
    let sq = [(p.0 - r, p.1 - r), (p.0 + r, p.1 + r)];
    if hollow {
        area.draw(&Rectangle::new(sq, fill(style::PAPER)))?;
        area.draw(&Rectangle::new(sq, stroke(style::INK, 2)))?;
    } else {
        area.draw(&Rectangle::new(sq, fill(style::INK)))?;
    }
    Ok(())
}

fn superscript(n: u32) -> String {
    const D: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];
    n.to_string()
        .chars()
        .map(|c| D[c.to_digit(10).unwrap_or(0) as usize])
        .collect()
}

/// The caption of a coefficient part: its terms, e.g. `CAa0 + CAm1·(M − M_ref)`.
fn part_caption(d: &CampaignData, c: Coefficient, a: u32) -> String {
    let mut powers: Vec<u32> = d
        .sources
        .iter()
        .flat_map(|s| s.coefficients.iter())
        .filter(|t| t.coefficient == c && t.alpha_power == a)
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

fn coefficients<DB: DrawingBackend>(
    d: &CampaignData,
    area: &Area<DB>,
    title: &str,
) -> Result<(), DrawError>
where
    DB::ErrorType: 'static,
{
    let keys = vec![
        (
            Key::PointBar(style::FIT),
            "single-shot fit \u{b1}1\u{3c3}".to_string(),
        ),
        (Key::Group(true), "explicit group fit".to_string()),
        (
            Key::Group(false),
            "Mach-bin group fit (bar: its Mach span)".to_string(),
        ),
    ];
    let body = frame(area, title, &keys)?;
    if d.terms.is_empty() {
        body.draw(&Text::new(
            "no converged fit".to_string(),
            (40, 40),
            text_style(style::LABEL_PX, &style::MUTED, HPos::Left, VPos::Top),
        ))?;
        return Ok(());
    }
    let rows = d.terms.len().div_ceil(2);
    let panels = body.split_evenly((rows, 2));
    let xr = padded(extent(d.sources.iter().flat_map(|s| s.mach_range)), 0.04);
    for (&(c, a), pa) in d.terms.iter().zip(&panels) {
        let pts: Vec<PartPoint> = d
            .sources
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
            .collect();
        // Range: every value, and the groups' ±σ; single-shot bars only where they do not swamp it.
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
        let yr = padded(full, 0.08);
        let mut chart = panel(
            pa,
            &part_caption(d, c, a),
            xr.clone(),
            yr.clone(),
            "Mach number M",
            &format!("{c} \u{3b1}_t{} part", superscript(a)),
        )?;
        let clip = |y: f64| y.clamp(yr.start, yr.end);
        // Singles first, groups on top.
        for pass in [SourceKind::Single, SourceKind::Group] {
            for p in pts.iter().filter(|p| p.kind == pass) {
                let (m, span, v, sg, kind, ex) =
                    (p.mach, p.span, p.value, p.sigma, p.kind, p.explicit);
                let group = kind == SourceKind::Group;
                let ink = if group { style::INK } else { style::FIT };
                if let Some(s) = sg {
                    let (lo, hi) = (v - s, v + s);
                    chart.draw_series(std::iter::once(PathElement::new(
                        vec![(m, clip(lo)), (m, clip(hi))],
                        stroke(ink, if group { 2 } else { 1 }),
                    )))?;
                    for (end, clipped, up) in [(hi, hi > yr.end, true), (lo, lo < yr.start, false)]
                    {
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
            }
        }
    }
    // A free cell (odd number of panels) says how to read the figure.
    if let Some(free) = panels.get(d.terms.len()) {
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
            "Group bars: 1\u{3c3} vertically, the group's Mach span horizontally.".to_string(),
            "Arrowheads: a 1\u{3c3} bar that runs off the panel.".to_string(),
        ];
        for (i, l) in lines.iter().enumerate() {
            free.draw(&Text::new(
                l.clone(),
                (40, 70 + 34 * i as i32),
                text_style(style::TICK_PX, &style::MUTED, HPos::Left, VPos::Top),
            ))?;
        }
    }
    Ok(())
}

fn amplitude<DB: DrawingBackend>(
    d: &CampaignData,
    area: &Area<DB>,
    title: &str,
) -> Result<(), DrawError>
where
    DB::ErrorType: 'static,
{
    let keys: Vec<(Key, String)> = d
        .shots
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let (c, m) = shot_style(i);
            (Key::LineMarker(c, m), s.fit.shot.clone())
        })
        .collect();
    let body = frame(area, title, &keys)?;
    let deg = 1f64.to_degrees();
    let xr = padded(
        extent(
            d.shots
                .iter()
                .flat_map(|s| s.dense.samples.iter().map(|p| p.mach)),
        ),
        0.02,
    );
    let y_hi = extent(d.shots.iter().flat_map(|s| {
        s.dense.samples.iter().map(|p| p.alpha_t_rad * deg).chain(
            s.stations
                .iter()
                .filter_map(|p| p.measured_flow.map(|f| f.alpha_t_rad * deg)),
        )
    }))
    .map_or(1.0, |e| e.1);
    let yr = 0.0..(y_hi * 1.06).max(0.1);
    let (top, bottom) = {
        let (_, h) = body.dim_in_pixel();
        body.split_vertically((h as f64 * 0.58) as u32)
    };
    let mut chart = panel(
        &top,
        "\u{3b1}_t: measured (points) and fitted (curves)",
        xr.clone(),
        yr.clone(),
        "Mach number M",
        "\u{3b1}_t (deg)",
    )?;
    for (i, s) in d.shots.iter().enumerate() {
        let (c, _) = shot_style(i);
        chart.draw_series(LineSeries::new(
            s.dense
                .samples
                .iter()
                .map(|p| (p.mach, p.alpha_t_rad * deg)),
            stroke(c, 1),
        ))?;
    }
    for (i, s) in d.shots.iter().enumerate() {
        let (c, m) = shot_style(i);
        for p in &s.stations {
            if let Some(f) = p.measured_flow {
                let at = (p.model.mach, f.alpha_t_rad * deg);
                shot_point(&mut chart, at, c, m, 3)?;
            }
        }
    }
    let env_hi = extent(
        d.shots
            .iter()
            .flat_map(|s| s.envelope.peaks.iter().map(|e| e.alpha_t_rad * deg)),
    )
    .map_or(1.0, |e| e.1);
    let (xr_start, xr_end) = (xr.start, xr.end);
    // [stability hook, issue 13] room for the groups' limit cycles.
    let groups = stability_groups(d);
    let env_hi = crate::report::stability::limit_cycle_top_deg(&groups)
        .map_or(env_hi, |t| env_hi.max(t / 1.08));
    let mut chart = panel(
        &bottom,
        "amplitude envelope: per-cycle peaks of the fitted \u{3b1}_t (labels at each shot's start); dashed: predicted, grey: limit cycles \u{b1}1\u{3c3}",
        xr,
        0.0..(env_hi * 1.08).max(0.1),
        "Mach number M",
        "peak \u{3b1}_t (deg)",
    )?;
    // [stability hook, issue 13] limit cycles of the groups and the shots' predicted envelopes.
    let colours: Vec<_> = (0..d.shots.len()).map(|i| shot_style(i).0).collect();
    crate::report::stability::campaign_amplitude_overlay(
        &mut chart,
        &d.shots,
        &colours,
        &groups,
        env_hi * 1.08,
    )?;
    for (i, s) in d.shots.iter().enumerate() {
        let (c, m) = shot_style(i);
        let pts: Vec<(f64, f64)> = s
            .envelope
            .peaks
            .iter()
            .map(|e| (e.mach, e.alpha_t_rad * deg))
            .collect();
        chart.draw_series(LineSeries::new(pts.clone(), stroke(c, 2)))?;
        for &p in &pts {
            shot_point(&mut chart, p, c, m, 4)?;
        }
        // The shot id at the envelope's high-Mach end (its start), inside the plotting area.
        if let Some(&(mx, my)) = pts.iter().max_by(|a, b| a.0.total_cmp(&b.0)) {
            let near_edge = mx > xr_end - 0.07 * (xr_end - xr_start);
            let (pos, off) = if near_edge {
                (Pos::new(HPos::Right, VPos::Bottom), (-4, -8))
            } else {
                (Pos::new(HPos::Left, VPos::Center), (9, 0))
            };
            chart.draw_series(std::iter::once(
                EmptyElement::at((mx, my))
                    + Text::new(
                        s.fit.shot.clone(),
                        off,
                        bold(style::NOTE_PX).color(&c).pos(pos),
                    ),
            ))?;
        }
    }
    Ok(())
}

/// A shot's marker at a data point.
fn shot_point<DB: DrawingBackend>(
    chart: &mut Chart<DB>,
    at: (f64, f64),
    c: RGBColor,
    m: Marker,
    r: i32,
) -> Result<(), DrawError>
where
    DB::ErrorType: 'static,
{
    let e = EmptyElement::at(at);
    match m {
        Marker::Circle => {
            chart.draw_series(std::iter::once(e + Circle::new((0, 0), r as u32, fill(c))))?
        }
        Marker::Triangle => chart.draw_series(std::iter::once(
            e + TriangleMarker::new((0, 0), r + 2, fill(c)),
        ))?,
        Marker::Square => chart.draw_series(std::iter::once(
            e + Rectangle::new([(-r, -r), (r, r)], fill(c)),
        ))?,
        Marker::Cross => {
            chart.draw_series(std::iter::once(e + Cross::new((0, 0), r + 1, stroke(c, 2))))?
        }
    };
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// Files

fn draw_err(fig: CampaignFigure) -> impl Fn(DrawError) -> ReportError {
    move |e| ReportError::Draw {
        figure: fig.slug().into(),
        message: e.0,
    }
}

/// Render a figure into an RGB buffer.
pub fn render_rgb(
    fig: CampaignFigure,
    d: &CampaignData,
) -> Result<(Vec<u8>, u32, u32), ReportError> {
    let (w, h) = fig.size_px(d);
    let mut buf = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        fig.draw(d, &root).map_err(draw_err(fig))?;
        root.present()
            .map_err(|e| draw_err(fig)(DrawError(e.to_string())))?;
    }
    Ok((buf, w, h))
}

/// Write a figure as PNG (to a hidden temporary sibling, then renamed).
pub fn write_png(fig: CampaignFigure, d: &CampaignData, path: &Path) -> Result<(), ReportError> {
    let (buf, w, h) = render_rgb(fig, d)?;
    let name = path
        .file_name()
        .map_or_else(|| "figure".into(), |n| n.to_string_lossy().into_owned());
    // The encoder picks the format by extension: the temporary name ends in `.png`.
    let tmp = path.with_file_name(format!(".{name}.{}.tmp.png", std::process::id()));
    {
        let e = |m: String| draw_err(fig)(DrawError(format!("{}: {m}", tmp.display())));
        let mut backend = BitMapBackend::new(&tmp, (w, h));
        backend
            .blit_bitmap((0, 0), (w, h), &buf)
            .map_err(|x| e(x.to_string()))?;
        backend.present().map_err(|x| e(x.to_string()))?;
    }
    std::fs::rename(&tmp, path).map_err(|source| ReportError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// Width at which a figure is drawn for its PDF page, px; the drawing is then scaled to the text
/// width (880 units), so the page shows the PNG's layout with text at ≈ 0.77 of the PNG's size
/// (tick labels ≈ 7.8 pt) instead of cramming the panels into fewer units at full text size.
pub const PAGE_FIGURE_W: u32 = 1150;

/// A figure as a PDF page (SVG): the figure at full text width, its caption below.
pub fn figure_page(
    fig: CampaignFigure,
    number: usize,
    d: &CampaignData,
) -> Result<String, ReportError> {
    let (w, h) = fig.size_px(d);
    let fw = PAGE_W - 2.0 * MARGIN_X;
    let max_h = PAGE_H - pages::TOP - 230.0;
    let mut vw = PAGE_FIGURE_W;
    let mut vh = (f64::from(vw) * f64::from(h) / f64::from(w)).round() as u32;
    let mut scale = fw / f64::from(vw);
    if f64::from(vh) * scale > max_h {
        // Too tall for the page at full width: keep the height, draw a wider canvas.
        scale = max_h / f64::from(vh);
        vw = (fw / scale).round() as u32;
        vh = (max_h / scale).round() as u32;
    }
    let mut fig_svg = String::new();
    {
        let root = SVGBackend::with_string(&mut fig_svg, (vw, vh)).into_drawing_area();
        fig.draw(d, &root).map_err(draw_err(fig))?;
        root.present()
            .map_err(|e| draw_err(fig)(DrawError(e.to_string())))?;
    }
    // The figure's elements without their <svg> wrapper, placed by a transform.
    let inner = {
        let start = fig_svg
            .find("<svg")
            .and_then(|i| fig_svg[i..].find('>').map(|j| i + j + 1))
            .unwrap_or(0);
        let end = fig_svg.rfind("</svg>").unwrap_or(fig_svg.len());
        &fig_svg[start..end]
    };
    let fh = f64::from(vh) * scale;
    let mut page = pages::SvgPage::default().finish();
    let extra = format!(
        "<g transform=\"translate({MARGIN_X:.1} {:.1}) scale({scale:.6})\">\n{inner}</g>\n",
        pages::TOP
    );
    let k = page.rfind("</svg>").unwrap_or(page.len());
    page.insert_str(k, &extra);
    let caption = format!("Figure {number}. {}", fig.caption(d));
    pages::append_caption(&mut page, &caption, pages::TOP + fh, fw);
    Ok(page)
}

fn range_text(r: Option<[f64; 2]>, dec: usize) -> String {
    r.map_or("\u{2013}".into(), |[a, b]| {
        format!("{a:.dec$}\u{2013}{b:.dec$}")
    })
}

fn outcome_text(o: Outcome) -> &'static str {
    match o {
        Outcome::Converged => "converged",
        Outcome::NotConverged => "not converged",
        Outcome::InvalidInput => "invalid input",
        Outcome::FitError => "fit error",
        Outcome::Skipped => "skipped",
    }
}

fn date_string(t: [u16; 6]) -> String {
    format!(
        "{:04}-{:02}-{:02} {:02}:{:02}:{:02} UTC",
        t[0], t[1], t[2], t[3], t[4], t[5]
    )
}

/// The text pages: campaign, shots, groups, failures, group terms.
fn front_pages(doc: &mut Document, d: &CampaignData, made: [u16; 6]) {
    let run = d.run;
    let c = &run.campaign;
    doc.title(&format!("Campaign report: {}", c.name));
    doc.paragraph(
        &format!(
            "Made {} by rangefit {} from {}.",
            date_string(made),
            env!("CARGO_PKG_VERSION"),
            c.path.display()
        ),
        pages::BODY,
        true,
    );
    if !c.description.is_empty() {
        doc.paragraph(&c.description, pages::BODY, false);
    }
    let n_ok = run.shots.iter().filter(|s| s.outcome.is_success()).count();
    let g_ok = run.groups.iter().filter(|g| g.outcome.is_success()).count();
    let kv: Vec<(String, String)> = vec![
        (
            "shots".into(),
            format!("{} files, {n_ok} converged", run.shots.len()),
        ),
        (
            "groups".into(),
            format!(
                "{} formed ({} explicit, {} by Mach-bin rules), {g_ok} converged",
                run.groups.len(),
                run.groups
                    .iter()
                    .filter(|g| g.origin == GroupOrigin::Explicit)
                    .count(),
                run.groups
                    .iter()
                    .filter(|g| g.origin != GroupOrigin::Explicit)
                    .count()
            ),
        ),
        (
            "fit configuration".into(),
            c.config.path.as_ref().map_or(
                "built-in default (CA.a0, CN.a1, Cm.a1, Cmqs.a0)".into(),
                |p| c.display_path(p),
            ),
        ),
        (
            "per-shot overrides".into(),
            if c.overrides.is_empty() {
                "none".into()
            } else {
                c.overrides
                    .iter()
                    .map(|(id, s)| {
                        format!(
                            "{id}: {}",
                            s.path
                                .as_ref()
                                .map_or("default".into(), |p| c.display_path(p))
                        )
                    })
                    .collect::<Vec<_>>()
                    .join(", ")
            },
        ),
    ];
    doc.key_values(&kv, MARGIN_X + 230.0);

    doc.heading("Shots");
    let x = |f: f64| MARGIN_X + f;
    let cols = [
        Column::new("shot", x(0.0), Align::Left),
        Column::new("status", x(100.0), Align::Left),
        Column::new("Mach", x(330.0), Align::Right),
        Column::new("\u{3b1}_t (deg)", x(450.0), Align::Right),
        Column::new("Re (10\u{2076})", x(570.0), Align::Right),
        Column::new("\u{3c7}\u{b2}_\u{3bd}", x(650.0), Align::Right),
        Column::new("rms \u{3b8}, \u{3c8} (deg)", x(800.0), Align::Right),
        Column::new("iter.", x(870.0), Align::Right),
    ];
    let rows: Vec<Vec<Cell>> = run
        .shots
        .iter()
        .map(|s| {
            let f = s.fit.as_ref();
            let status = match (s.outcome, f) {
                (Outcome::NotConverged, Some(f)) => format!("{:?}", f.status),
                (o, _) => outcome_text(o).into(),
            };
            vec![
                s.id().into(),
                status.into(),
                range_text(f.map(|f| f.mach_range), 2).into(),
                range_text(f.map(|f| f.alpha_t_range_deg), 1).into(),
                range_text(
                    f.map(|f| [f.reynolds_range[0] / 1e6, f.reynolds_range[1] / 1e6]),
                    2,
                )
                .into(),
                f.map_or("\u{2013}".into(), |f| format!("{:.3}", f.reduced_chi2))
                    .into(),
                f.map_or("\u{2013}".into(), |f| {
                    let r = &f.residual_rms;
                    let g = |v: Option<f64>| v.map_or("\u{2013}".into(), |v| format!("{v:.3}"));
                    format!("{}, {}", g(r.pitch_deg), g(r.yaw_deg))
                })
                .into(),
                f.map_or(String::new(), |f| f.iterations.to_string()).into(),
            ]
        })
        .collect();
    doc.table(&cols, &rows, pages::SMALL);

    doc.heading("Groups (multiple fits)");
    doc.paragraph(
        "Each group fits its shots together: shared aerodynamic terms, each shot its own initial \
         state, started from the single-shot fits. In the tables of shared terms below, best \
         single \u{3c3} is the smallest \u{3c3} of the term among the members' single-shot fits, \
         and gain is best single \u{3c3} / group \u{3c3}.",
        pages::BODY,
        true,
    );
    let cols = [
        Column::new("group", x(0.0), Align::Left),
        Column::new("formed by", x(190.0), Align::Left),
        Column::new("shots", x(330.0), Align::Left),
        Column::new("status", x(580.0), Align::Left),
        Column::new("Mach", x(780.0), Align::Right),
        Column::new("\u{3c7}\u{b2}_\u{3bd}", x(870.0), Align::Right),
    ];
    let rows: Vec<Vec<Cell>> = run
        .groups
        .iter()
        .map(|g| {
            let r = g.result.as_ref();
            vec![
                g.name.clone().into(),
                match &g.origin {
                    GroupOrigin::Explicit => "campaign file".to_string(),
                    GroupOrigin::MachBin { rule, .. } => format!("Mach-bin rule {}", rule + 1),
                }
                .into(),
                g.shots.join(", ").into(),
                outcome_text(g.outcome).into(),
                range_text(r.map(|r| r.mach_range), 2).into(),
                r.map_or("\u{2013}".into(), |r| format!("{:.3}", r.reduced_chi2))
                    .into(),
            ]
        })
        .collect();
    doc.table(&cols, &rows, pages::SMALL);

    let failures = run.failures();
    doc.heading("Failures and warnings");
    if failures.is_empty() && run.warnings.is_empty() && d.not_drawn.is_empty() {
        doc.paragraph("None: every shot and group converged.", pages::BODY, false);
    }
    for f in &failures {
        doc.paragraph(f, pages::BODY, false);
    }
    for w in &run.warnings {
        doc.paragraph(&format!("warning: {w}"), pages::BODY, false);
    }
    for (id, e) in &d.not_drawn {
        doc.paragraph(&format!("{id}: not drawn: {e}"), pages::BODY, false);
    }

    // Group terms against the best single-shot σ of their members.
    for g in &run.groups {
        let Some(r) = g.result.as_ref() else { continue };
        // Keep a group's heading, note and table on one page.
        doc.ensure(
            pages::HEADING * 3.0
                + 3.0 * pages::BODY * 1.45
                + (r.coefficients.len() + 2) as f64 * pages::SMALL * 1.45
                + 20.0,
        );
        doc.heading(&format!("Group {}: shared terms", g.name));
        doc.paragraph(
            &format!(
                "{} shots ({}), Mach {:.2} to {:.2}, \u{3b1}_t {:.1} to {:.1} deg, M_ref = {}, \
                 {:?}, {} iterations.",
                r.shots.len(),
                r.shots.join(", "),
                r.mach_range[0],
                r.mach_range[1],
                r.alpha_t_range_deg[0],
                r.alpha_t_range_deg[1],
                format_number(r.mach_ref),
                r.status,
                r.iterations
            ),
            pages::BODY,
            true,
        );
        let cols = [
            Column::new("term", x(0.0), Align::Left),
            Column::new("key", x(110.0), Align::Left),
            Column::new("group value", x(400.0), Align::Right),
            Column::new("\u{3c3}", x(520.0), Align::Right),
            Column::new("best single \u{3c3}", x(700.0), Align::Right),
            Column::new("gain", x(800.0), Align::Right),
        ];
        let rows: Vec<Vec<Cell>> = r
            .coefficients
            .iter()
            .map(|t| {
                let (v, s) = format_estimate(t.value, t.sigma.filter(|_| !t.fixed));
                let best = g
                    .shots
                    .iter()
                    .filter_map(|id| run.shot(id)?.converged_fit()?.term(&t.key)?.sigma)
                    .fold(f64::INFINITY, f64::min);
                let (best_s, gain) = match (best.is_finite(), t.sigma) {
                    (true, Some(gs)) if gs > 0.0 => (
                        format_estimate(best, Some(best)).1,
                        format!("{:.1}\u{d7}", best / gs),
                    ),
                    (true, _) => (format_estimate(best, Some(best)).1, String::new()),
                    _ => (String::new(), String::new()),
                };
                vec![
                    t.name.clone().into(),
                    t.key.clone().into(),
                    v.into(),
                    s.into(),
                    best_s.into(),
                    gain.into(),
                ]
            })
            .collect();
        doc.table(&cols, &rows, pages::SMALL);
    }
}

/// The database pages: one table per coefficient, and the fit used at each Mach point.
fn database_pages(doc: &mut Document, db: &AeroDatabase, step: (f64, f64)) {
    doc.break_page();
    doc.heading("Aerodynamic database");
    doc.paragraph(
        &format!(
            "C_A, C_N, C_m and C_mqs on an \u{3b1}_t \u{d7} Mach grid (steps {} deg and {}), also \
             written to database.csv with the 1\u{3c3} of every cell. At each Mach point the fit \
             used is a converged fit whose Mach range contains the point: group fits first, then \
             the fit with the nearest mean Mach. Its model is evaluated at the \u{3b1}_t points \
             within the \u{3b1}_t range its stations covered (widened by half a step); \
             \u{2013}: no fit covers the cell (no extrapolation).",
            format_number(step.1),
            format_number(step.0)
        ),
        pages::BODY,
        true,
    );
    if db.mach.is_empty() {
        doc.paragraph(
            "No converged fit: the database is empty.",
            pages::BODY,
            false,
        );
        return;
    }
    // Columns: α_t, then one per Mach point (as many as fit; further Mach points continue in a
    // second block).
    let per_block = 9usize;
    let x0 = MARGIN_X + 70.0;
    for (ic, c) in COEFFICIENTS.iter().enumerate() {
        for (b, chunk) in (0..db.mach.len())
            .collect::<Vec<_>>()
            .chunks(per_block)
            .enumerate()
        {
            let w = (PAGE_W - MARGIN_X - x0) / per_block as f64;
            let mut cols = vec![Column::new("\u{3b1}_t \\ M", MARGIN_X, Align::Left)];
            for (k, &im) in chunk.iter().enumerate() {
                cols.push(Column::new(
                    &format!("{:.2}", db.mach[im]),
                    x0 + (k as f64 + 1.0) * w - 8.0,
                    Align::Right,
                ));
            }
            let rows: Vec<Vec<Cell>> = db
                .alpha_t_deg
                .iter()
                .enumerate()
                .map(|(ia, a)| {
                    let mut r: Vec<Cell> = vec![format!("{} deg", format_number(*a)).into()];
                    for &im in chunk {
                        r.push(match db.cells[ic][ia][im] {
                            Some(cell) => format_cell(cell.value, cell.sigma).into(),
                            None => "\u{2013}".into(),
                        });
                    }
                    r
                })
                .collect();
            doc.heading(&format!(
                "{}{}",
                coefficient_name(*c),
                if b > 0 { " (continued)" } else { "" }
            ));
            doc.table(&cols, &rows, pages::SMALL);
        }
    }
    doc.heading("Fit used at each Mach point");
    let x = |f: f64| MARGIN_X + f;
    let cols = [
        Column::new("Mach", x(0.0), Align::Left),
        Column::new("fit", x(120.0), Align::Left),
        Column::new("kind", x(420.0), Align::Left),
        Column::new("\u{3b1}_t covered (deg)", x(780.0), Align::Right),
    ];
    let rows: Vec<Vec<Cell>> = db
        .mach
        .iter()
        .zip(&db.sources)
        .map(|(m, s)| match s {
            Some(s) => vec![
                format!("{m:.2}").into(),
                s.name.clone().into(),
                match s.kind {
                    SourceKind::Group => "group (multiple fit)",
                    SourceKind::Single => "single shot",
                }
                .into(),
                format!(
                    "{:.1} to {:.1}",
                    s.alpha_t_cover_deg[0].max(0.0),
                    s.alpha_t_cover_deg[1]
                )
                .into(),
            ],
            None => vec![
                format!("{m:.2}").into(),
                "none".into(),
                String::new().into(),
                String::new().into(),
            ],
        })
        .collect();
    doc.table(&cols, &rows, pages::SMALL);
}

/// A database cell: the value to the σ's second significant digit, at most 4 decimals.
fn format_cell(v: f64, s: Option<f64>) -> String {
    match s {
        Some(s) if s > 0.0 && s.is_finite() => {
            let dec = ((1 - s.log10().floor() as i32).max(2) as usize).min(4);
            format!("{v:.dec$}")
        }
        _ => format!("{v:.4}"),
    }
}

fn coefficient_name(c: Coefficient) -> &'static str {
    match c {
        Coefficient::CA => "C_A: axial force",
        Coefficient::CN => "C_N: normal force",
        Coefficient::Cm => "C_m: pitching moment",
        Coefficient::Cmqs => "C_mqs: pitch-damping sum",
        Coefficient::Clp => "C_lp: roll damping",
        Coefficient::Cl0 => "C_l0: roll-driving moment",
        Coefficient::Cnp => "C_np: Magnus moment",
    }
}

/// [stability hook, issue 13] the converged group fits as stability sources.
fn stability_groups(d: &CampaignData) -> Vec<crate::analysis::stability::result::StabilitySource> {
    d.run
        .groups
        .iter()
        .filter_map(|g| g.converged_fit())
        .filter_map(crate::analysis::stability::result::StabilitySource::of_group)
        .collect()
}

/// All PDF pages of the campaign report (SVG), in order.
pub fn report_pages(d: &CampaignData, made: [u16; 6]) -> Result<Vec<String>, ReportError> {
    let mut doc = Document::new(&format!(
        "rangefit campaign report \u{2014} {}",
        d.run.campaign.name
    ));
    front_pages(&mut doc, d, made);
    for (i, fig) in CampaignFigure::ALL.iter().enumerate() {
        doc.push_page(figure_page(*fig, i + 1, d)?);
    }
    let g = &d.run.campaign.database;
    database_pages(&mut doc, d.database, (g.mach_step, g.alpha_t_step_deg));
    // [stability hook, issue 13] a dynamic-stability section per converged group fit.
    crate::report::stability::campaign_stability_sections(
        &mut doc,
        &stability_groups(d),
        CampaignFigure::ALL.len() + 1,
    )?;
    Ok(doc.finish(&date_string(made)))
}

/// Write the campaign figures (PNG) and `campaign-report.pdf` into `out` (created if missing);
/// returns the files written.
pub fn write_campaign_report(
    run: &CampaignRun,
    db: &AeroDatabase,
    out: &Path,
) -> Result<Vec<PathBuf>, ReportError> {
    std::fs::create_dir_all(out).map_err(|source| ReportError::Io {
        path: out.to_path_buf(),
        source,
    })?;
    let d = CampaignData::new(run, db);
    let made = utc_now();
    let mut written = Vec::new();
    for fig in CampaignFigure::ALL {
        let path = out.join(format!("campaign-{}.png", fig.slug()));
        write_png(fig, &d, &path)?;
        written.push(path);
    }
    let pages = report_pages(&d, made)?;
    let info = pdf::DocumentInfo {
        title: format!("rangefit campaign report: {}", run.campaign.name),
        subject: format!("{} shots, {} group fits", run.shots.len(), run.groups.len()),
        creator: format!("rangefit {}", env!("CARGO_PKG_VERSION")),
        created_utc: Some(made),
    };
    let bytes = pdf::assemble(
        &pages.into_iter().map(pdf::Page::a4).collect::<Vec<_>>(),
        &info,
    )?;
    let path = out.join("campaign-report.pdf");
    crate::output::write_atomic(&path, &bytes).map_err(|source| ReportError::Io {
        path: path.clone(),
        source,
    })?;
    written.push(path);
    Ok(written)
}
