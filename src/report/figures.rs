//! The figures of a shot report. Each figure draws into any plotters drawing area, so the same code
//! renders the PNG (`BitMapBackend`) and the PDF page (`SVGBackend`).
//!
//! Every figure has a title strip, one legend strip above its panels (legends never cover data),
//! labelled axes with units, and the palette of [`super::style`].

use super::data::{CoefficientCurve, ReportData, StationPoint};
use super::style::{self, bold, fill, font, stroke};
use crate::input::Channel;
use crate::physics::Coefficient;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::ops::Range;

/// A drawing area of any backend.
pub type Area<DB> = DrawingArea<DB, Shift>;
type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// A drawing failure (backend or font), in words.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct DrawError(pub String);

impl<E: std::error::Error + Send + Sync> From<DrawingAreaErrorKind<E>> for DrawError {
    fn from(e: DrawingAreaErrorKind<E>) -> Self {
        DrawError(e.to_string())
    }
}

/// The figures of a shot report, in report order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Figure {
    /// Pitch and yaw (and roll when measured) vs distance.
    Attitude,
    /// α_t vs distance and vs Mach with the amplitude envelope.
    AlphaT,
    /// α vs β, the yaw-plane trace.
    YawPlane,
    /// Y and Z vs distance.
    Swerve,
    /// Speed and Mach vs distance.
    Velocity,
    /// Residuals per channel vs station.
    Residuals,
    /// C_m, C_mqs, C_A, C_N vs α_t with 1σ bands.
    Coefficients,
    /// The correlation matrix as a heat map.
    Correlation,
}

impl Figure {
    /// All figures in report order.
    pub const ALL: [Figure; 8] = [
        Figure::Attitude,
        Figure::AlphaT,
        Figure::YawPlane,
        Figure::Swerve,
        Figure::Velocity,
        Figure::Residuals,
        Figure::Coefficients,
        Figure::Correlation,
    ];

    /// File-name part: `<shot>-<slug>.png`.
    pub fn slug(self) -> &'static str {
        match self {
            Figure::Attitude => "attitude",
            Figure::AlphaT => "alpha-t",
            Figure::YawPlane => "yaw-plane",
            Figure::Swerve => "swerve",
            Figure::Velocity => "velocity",
            Figure::Residuals => "residuals",
            Figure::Coefficients => "coefficients",
            Figure::Correlation => "correlation",
        }
    }

    /// Title, drawn in the figure.
    pub fn title(self) -> &'static str {
        match self {
            Figure::Attitude => "Attitude: Euler angles vs distance",
            Figure::AlphaT => "Total angle of attack and its amplitude envelope",
            Figure::YawPlane => "Yaw-plane trace: \u{3b1} vs \u{3b2}",
            Figure::Swerve => "Swerve: lateral and vertical position vs distance",
            Figure::Velocity => "Speed and Mach number vs distance",
            Figure::Residuals => "Residuals (measured \u{2212} fitted) per channel",
            Figure::Coefficients => "Aerodynamic coefficients vs total angle of attack",
            Figure::Correlation => "Correlation matrix of the fitted parameters",
        }
    }

    /// Caption for the PDF page.
    pub fn caption(self, d: &ReportData) -> String {
        match self {
            Figure::Attitude => "Measured Euler angles (Z-Y-X: pitch \u{3b8} nose up, yaw \u{3c8} \
                nose right) with their 1\u{3c3} bars, and the fitted 6-DoF trajectory sampled \
                densely between the first and the last station."
                .into(),
            Figure::AlphaT => format!(
                "Fitted \u{3b1}_t, the 'measured' \u{3b1}_t (measured attitude with the fitted \
                 velocity), and the per-cycle extrema of the fitted \u{3b1}_t: {} peaks (the \
                 amplitude envelope) and {} minima.",
                d.envelope.peaks.len(),
                d.envelope.troughs.len()
            ),
            Figure::YawPlane => "Pitch-plane angle of attack \u{3b1} = atan2(w, u) against \
                sideslip \u{3b2} = asin(v/V), equal scales; measured points use the measured \
                attitude with the fitted velocity."
                .into(),
            Figure::Swerve => "Range-frame Y (right looking downrange) and Z (down) of the centre \
                of gravity, measured with 1\u{3c3} bars, and fitted."
                .into(),
            Figure::Velocity => "Fitted air speed and Mach number. Measured speeds are finite \
                differences of consecutive measured positions (\u{394}s/\u{394}t, at the \
                midpoint); the middle panel compares them with the fitted \u{394}s/\u{394}t \
                over the same intervals, with the 1\u{3c3} from the position \u{3c3}'s."
                .into(),
            Figure::Residuals => "Residuals measured \u{2212} fitted per station in downrange \
                order; grey band \u{b1}1\u{3c3} (the \u{3c3} used in the fit). Circled: beyond \
                the outlier threshold; crossed: rejected (left out of the fit)."
                .into(),
            Figure::Coefficients => format!(
                "Coefficients at the mean Mach number of the shot, M = {:.3} (M_ref = {}), with \
                 the delta-method 1\u{3c3} band g\u{1d40}\u{3a3}g from the term \u{3c3}'s and \
                 correlations; solid over the \u{3b1}_t range the stations covered ({:.2}\u{b0} \
                 to {:.2}\u{b0}), dashed beyond it.",
                d.mean_mach, d.fit.mach_ref, d.alpha_t_covered_deg[0], d.alpha_t_covered_deg[1]
            ),
            Figure::Correlation => "Correlations of the free parameters (aerodynamic terms and \
                initial state) from the scaled covariance; blue negative, vermillion positive."
                .into(),
        }
    }

    /// PNG size in pixels (the PDF page keeps the aspect ratio).
    pub fn size_px(self, d: &ReportData) -> (u32, u32) {
        match self {
            Figure::Attitude if d.measured(Channel::Roll) => (1200, 1200),
            Figure::Velocity => (1200, 1200),
            Figure::Attitude | Figure::AlphaT | Figure::Swerve => (1200, 900),
            Figure::YawPlane => (1000, 1000),
            Figure::Residuals => (1400, 1150),
            Figure::Coefficients => (1400, 1100),
            Figure::Correlation => {
                let n = d.fit.correlation.names.len() as u32;
                let side = (n * 38 + 300).clamp(900, 1400);
                (side + 80, side)
            }
        }
    }

    /// Draw the figure into `area`.
    pub fn draw<DB: DrawingBackend>(self, d: &ReportData, area: &Area<DB>) -> Result<(), DrawError>
    where
        DB::ErrorType: 'static,
    {
        area.fill(&style::PAPER)?;
        match self {
            Figure::Attitude => attitude(d, area, self.title()),
            Figure::AlphaT => alpha_t(d, area, self.title()),
            Figure::YawPlane => yaw_plane(d, area, self.title()),
            Figure::Swerve => swerve(d, area, self.title()),
            Figure::Velocity => velocity(d, area, self.title()),
            Figure::Residuals => residuals(d, area, self.title()),
            Figure::Coefficients => coefficients(d, area, self.title()),
            Figure::Correlation => correlation(d, area, self.title()),
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Building blocks

/// A legend key.
#[derive(Debug, Clone, Copy)]
enum Key {
    Line(RGBColor),
    Dashed(RGBColor),
    PointBar(RGBColor),
    Point(RGBColor),
    Triangle(RGBColor),
    Band(RGBColor),
    Ring(RGBColor),
    Cross(RGBColor),
}

const MARGIN: i32 = 18;
const TITLE_H: i32 = 44;
const LEGEND_ROW_H: i32 = 30;

fn text_style(px: f64, c: &'static RGBColor, h: HPos, v: VPos) -> TextStyle<'static> {
    font(px).color(c).pos(Pos::new(h, v))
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
    // Lay the keys out in rows, wrapping at the figure width.
    let lf: TextStyle = font(style::TICK_PX).into();
    let mut rows: Vec<Vec<(Key, &str, i32)>> = vec![Vec::new()];
    let mut x = MARGIN;
    for (k, label) in keys {
        let (tw, _) = area.estimate_text_size(label, &lf)?;
        let wdt = 44 + tw as i32 + 26;
        if x + wdt > w as i32 - MARGIN && !rows.last().is_some_and(|r| r.is_empty()) {
            rows.push(Vec::new());
            x = MARGIN;
        }
        rows.last_mut().expect("a row").push((*k, label, x));
        x += wdt;
    }
    let n_rows = if keys.is_empty() {
        0
    } else {
        rows.len() as i32
    };
    for (r, row) in rows.iter().enumerate() {
        let yc = TITLE_H + 8 + r as i32 * LEGEND_ROW_H + LEGEND_ROW_H / 2;
        for &(k, label, x0) in row {
            draw_key(area, k, (x0, yc))?;
            area.draw(&Text::new(
                label.to_string(),
                (x0 + 44, yc),
                text_style(style::TICK_PX, &style::INK, HPos::Left, VPos::Center),
            ))?;
        }
    }
    let top = TITLE_H + 8 + n_rows * LEGEND_ROW_H + 6;
    Ok(area.split_vertically(top).1)
}

fn draw_key<DB: DrawingBackend>(
    area: &Area<DB>,
    k: Key,
    (x, y): (i32, i32),
) -> Result<(), DrawError> {
    let mid = (x + 18, y);
    match k {
        Key::Line(c) => area.draw(&PathElement::new(
            vec![(x, y), (x + 36, y)],
            stroke(c, style::CURVE_W + 1),
        ))?,
        Key::Dashed(c) => {
            for i in 0..3 {
                area.draw(&PathElement::new(
                    vec![(x + i * 14, y), (x + i * 14 + 8, y)],
                    stroke(c, style::CURVE_W + 1),
                ))?;
            }
        }
        Key::PointBar(c) => {
            area.draw(&PathElement::new(
                vec![(mid.0, y - 10), (mid.0, y + 10)],
                stroke(style::SIGMA_BAR, 1),
            ))?;
            area.draw(&Circle::new(mid, style::POINT_R, fill(c)))?;
        }
        Key::Point(c) => area.draw(&Circle::new(mid, style::POINT_R, fill(c)))?,
        Key::Triangle(c) => {
            area.draw(&PathElement::new(vec![(x, y), (x + 36, y)], stroke(c, 2)))?;
            area.draw(&TriangleMarker::new(mid, 7, fill(c)))?;
        }
        Key::Band(c) => area.draw(&Rectangle::new([(x, y - 9), (x + 36, y + 9)], fill(c)))?,
        Key::Ring(c) => {
            area.draw(&Circle::new(mid, style::POINT_R, fill(style::MEASURED)))?;
            area.draw(&Circle::new(mid, 10, stroke(c, 2)))?;
        }
        Key::Cross(c) => {
            area.draw(&Circle::new(mid, style::POINT_R, fill(style::MEASURED)))?;
            area.draw(&Cross::new(mid, 9, stroke(c, 2)))?;
        }
    }
    Ok(())
}

/// Finite `[min, max]` of values, if any.
pub(crate) fn extent(values: impl IntoIterator<Item = f64>) -> Option<(f64, f64)> {
    values
        .into_iter()
        .filter(|v| v.is_finite())
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
}

/// `[lo, hi]` widened by `frac` of the span each side (and opened up when degenerate).
pub(crate) fn padded(e: Option<(f64, f64)>, frac: f64) -> Range<f64> {
    let (lo, hi) = e.unwrap_or((0.0, 1.0));
    let span = hi - lo;
    if span <= 1e-12 * lo.abs().max(hi.abs()).max(1e-300) {
        let h = (lo.abs() * 0.05).max(1e-6);
        return (lo - h)..(hi + h);
    }
    (lo - frac * span)..(hi + frac * span)
}

/// Tick label: enough decimals for the tick step, trailing zeros trimmed, ASCII minus.
pub(crate) fn tick_formatter(range: &Range<f64>) -> impl Fn(&f64) -> String {
    let step = (range.end - range.start).abs() / 8.0;
    let decimals = if step > 0.0 && step.is_finite() {
        ((-step.log10()).ceil().max(0.0) as usize + 1).min(8)
    } else {
        2
    };
    move |v: &f64| {
        let s = format!("{:.*}", decimals, v);
        let s = if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        };
        if s == "-0" {
            "0".into()
        } else {
            s
        }
    }
}

/// A panel: caption, labelled axes, opaque grid.
pub(crate) fn panel<'a, DB: DrawingBackend>(
    area: &'a Area<DB>,
    caption: &str,
    x: Range<f64>,
    y: Range<f64>,
    x_label: &str,
    y_label: &str,
) -> Result<Chart<'a, DB>, DrawError> {
    let fx = tick_formatter(&x);
    let fy = tick_formatter(&y);
    let mut b = ChartBuilder::on(area);
    b.margin(12)
        .margin_right(28)
        .x_label_area_size(58)
        .y_label_area_size(96);
    if !caption.is_empty() {
        b.caption(caption, bold(style::PANEL_TITLE_PX));
    }
    let mut chart = b.build_cartesian_2d(x, y)?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .axis_desc_style(font(style::LABEL_PX))
        .label_style(font(style::TICK_PX))
        .light_line_style(style::GRID_LIGHT)
        .bold_line_style(style::GRID_BOLD)
        .max_light_lines(4)
        .axis_style(style::INK)
        .x_labels(9)
        .y_labels(7)
        .x_label_formatter(&fx)
        .y_label_formatter(&fy)
        .draw()?;
    Ok(chart)
}

/// A note centred in an area (e.g. "not measured").
fn note<DB: DrawingBackend>(area: &Area<DB>, caption: &str, text: &str) -> Result<(), DrawError> {
    let (w, h) = area.dim_in_pixel();
    area.draw(&Text::new(
        caption.to_string(),
        (w as i32 / 2, 16),
        bold(style::PANEL_TITLE_PX)
            .color(&style::INK)
            .pos(Pos::new(HPos::Center, VPos::Top)),
    ))?;
    area.draw(&Text::new(
        text.to_string(),
        (w as i32 / 2, h as i32 / 2),
        text_style(style::LABEL_PX, &style::MUTED, HPos::Center, VPos::Center),
    ))?;
    Ok(())
}

/// Outlier markers of a station channel at `p`.
fn outlier_marks<DB: DrawingBackend>(
    chart: &mut Chart<DB>,
    pts: &[((f64, f64), bool, bool)],
) -> Result<(), DrawError>
where
    DB::ErrorType: 'static,
{
    chart.draw_series(
        pts.iter()
            .filter(|p| p.1)
            .map(|&(p, _, _)| Circle::new(p, 10, stroke(style::FLAGGED, 2))),
    )?;
    chart.draw_series(
        pts.iter()
            .filter(|p| p.2)
            .map(|&(p, _, _)| Cross::new(p, 9, stroke(style::REJECTED, 2))),
    )?;
    Ok(())
}

/// Keys for outliers, when there are any among `channels`.
fn outlier_keys(d: &ReportData, channels: &[Channel]) -> Vec<(Key, String)> {
    let any = |f: &dyn Fn(&StationPoint, Channel) -> bool| {
        d.stations
            .iter()
            .any(|s| channels.iter().any(|&c| s.obs.get(c).is_some() && f(s, c)))
    };
    let mut k = Vec::new();
    if any(&|s, c| d.flagged(s, c)) {
        k.push((Key::Ring(style::FLAGGED), "flagged outlier".to_string()));
    }
    if any(&|s, c| d.rejected(s, c)) {
        k.push((
            Key::Cross(style::REJECTED),
            "rejected (not fitted)".to_string(),
        ));
    }
    k
}

/// Fitted curve plus measured points with σ bars, one station channel against downrange distance.
/// `scale` converts SI to the plotted unit.
fn channel_vs_x<DB: DrawingBackend>(
    d: &ReportData,
    area: &Area<DB>,
    ch: Channel,
    caption: &str,
    y_label: &str,
    scale: f64,
    model: impl Fn(&crate::analysis::FlightSample) -> f64,
) -> Result<(), DrawError>
where
    DB::ErrorType: 'static,
{
    let curve: Vec<(f64, f64)> = d
        .dense
        .samples
        .iter()
        .map(|s| (s.position_m[0], model(s) * scale))
        .collect();
    let meas: Vec<(f64, f64, f64, bool, bool)> = d
        .stations
        .iter()
        .filter_map(|s| {
            let v = s.obs.get(ch)?;
            Some((
                s.x_m,
                v * scale,
                s.obs.sigma[ch.index()] * scale,
                d.flagged(s, ch),
                d.rejected(s, ch),
            ))
        })
        .collect();
    let xr = padded(
        extent(curve.iter().map(|p| p.0).chain(meas.iter().map(|m| m.0))),
        0.02,
    );
    let yr = padded(
        extent(
            curve
                .iter()
                .map(|p| p.1)
                .chain(meas.iter().flat_map(|m| [m.1 - m.2, m.1 + m.2])),
        ),
        0.06,
    );
    let mut chart = panel(area, caption, xr, yr, "downrange distance X (m)", y_label)?;
    chart.draw_series(LineSeries::new(curve, stroke(style::FIT, style::CURVE_W)))?;
    chart.draw_series(meas.iter().map(|&(x, y, s, _, _)| {
        ErrorBar::new_vertical(x, y - s, y, y + s, stroke(style::SIGMA_BAR, 1), 8)
    }))?;
    chart.draw_series(
        meas.iter()
            .map(|&(x, y, _, _, _)| Circle::new((x, y), style::POINT_R, fill(style::MEASURED))),
    )?;
    let marks: Vec<_> = meas.iter().map(|&(x, y, _, f, r)| ((x, y), f, r)).collect();
    outlier_marks(&mut chart, &marks)?;
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// The figures

fn attitude<DB: DrawingBackend>(
    d: &ReportData,
    area: &Area<DB>,
    title: &str,
) -> Result<(), DrawError>
where
    DB::ErrorType: 'static,
{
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

fn alpha_t<DB: DrawingBackend>(
    d: &ReportData,
    area: &Area<DB>,
    title: &str,
) -> Result<(), DrawError>
where
    DB::ErrorType: 'static,
{
    let mut keys = vec![(Key::Line(style::FIT), "fitted \u{3b1}_t".to_string())];
    if !d.envelope.peaks.is_empty() {
        keys.push((
            Key::Triangle(style::ENVELOPE),
            "envelope: per-cycle peaks".to_string(),
        ));
    }
    if !d.envelope.troughs.is_empty() {
        keys.push((Key::Line(style::SECONDARY), "per-cycle minima".to_string()));
    }
    keys.push((
        Key::Point(style::MEASURED),
        "measured attitude, fitted velocity".to_string(),
    ));
    // [stability hook, issue 13] the envelope predicted by dA/ds = λ(A, M) A from the first peak.
    let predicted = super::stability::predicted_envelope(d);
    if predicted.is_some() {
        keys.push((
            Key::Dashed(style::MEASURED),
            "predicted envelope (\u{3be})".to_string(),
        ));
    }
    let body = frame(area, title, &keys)?;
    let panels = body.split_evenly((2, 1));
    let deg = 1f64.to_degrees();
    let measured: Vec<(f64, f64, f64)> = d
        .stations
        .iter()
        .filter_map(|s| {
            let f = s.measured_flow?;
            Some((s.x_m, s.model.mach, f.alpha_t_rad * deg))
        })
        .collect();
    let y_hi = extent(
        d.dense
            .samples
            .iter()
            .map(|s| s.alpha_t_rad * deg)
            .chain(measured.iter().map(|m| m.2)),
    )
    .map_or(1.0, |e| e.1);
    let yr = 0.0..(y_hi * 1.08).max(0.1);
    for (k, a) in panels.iter().enumerate() {
        let along = |s: &crate::analysis::FlightSample| {
            if k == 0 {
                s.position_m[0]
            } else {
                s.mach
            }
        };
        let xr = padded(extent(d.dense.samples.iter().map(along)), 0.02);
        let (caption, xl) = if k == 0 {
            ("\u{3b1}_t vs distance", "downrange distance X (m)")
        } else {
            (
                "\u{3b1}_t vs Mach number (flight runs right to left)",
                "Mach number M",
            )
        };
        let mut chart = panel(a, caption, xr, yr.clone(), xl, "\u{3b1}_t (deg)")?;
        chart.draw_series(LineSeries::new(
            d.dense
                .samples
                .iter()
                .map(|s| (along(s), s.alpha_t_rad * deg)),
            stroke(style::FIT, style::CURVE_W),
        ))?;
        let ex = |e: &crate::analysis::envelope::Extremum| {
            (if k == 0 { e.x_m } else { e.mach }, e.alpha_t_rad * deg)
        };
        chart.draw_series(LineSeries::new(
            d.envelope.troughs.iter().map(ex),
            stroke(style::SECONDARY, 2),
        ))?;
        chart.draw_series(LineSeries::new(
            d.envelope.peaks.iter().map(ex),
            stroke(style::ENVELOPE, 3),
        ))?;
        chart.draw_series(
            d.envelope
                .peaks
                .iter()
                .map(|e| TriangleMarker::new(ex(e), 7, fill(style::ENVELOPE))),
        )?;
        // [stability hook, issue 13]
        if let Some(p) = &predicted {
            chart.draw_series(DashedLineSeries::new(
                p.iter()
                    .map(|&(x, m, a)| (if k == 0 { x } else { m }, a))
                    .filter(|q| q.1 <= yr.end),
                10,
                7,
                stroke(style::MEASURED, 2),
            ))?;
        }
        chart.draw_series(measured.iter().map(|&(x, m, a)| {
            Circle::new(
                (if k == 0 { x } else { m }, a),
                style::POINT_R,
                fill(style::MEASURED),
            )
        }))?;
    }
    Ok(())
}

fn yaw_plane<DB: DrawingBackend>(
    d: &ReportData,
    area: &Area<DB>,
    title: &str,
) -> Result<(), DrawError>
where
    DB::ErrorType: 'static,
{
    let keys = vec![
        (Key::Line(style::FIT), "fitted".to_string()),
        (
            Key::Point(style::MEASURED),
            "measured attitude, fitted velocity".to_string(),
        ),
        (Key::Ring(style::SECONDARY), "first station".to_string()),
    ];
    let body = frame(area, title, &keys)?;
    let deg = 1f64.to_degrees();
    let curve: Vec<(f64, f64)> = d
        .dense
        .samples
        .iter()
        .map(|s| (s.beta_rad * deg, s.alpha_rad * deg))
        .collect();
    let meas: Vec<(f64, f64)> = d
        .stations
        .iter()
        .filter_map(|s| {
            s.measured_flow
                .map(|f| (f.beta_rad * deg, f.alpha_rad * deg))
        })
        .collect();
    let ex = extent(curve.iter().chain(&meas).map(|p| p.0)).unwrap_or((-1.0, 1.0));
    let ey = extent(curve.iter().chain(&meas).map(|p| p.1)).unwrap_or((-1.0, 1.0));
    // Equal scales: the plotting rectangle is the area less the label areas and margins of `panel`.
    let (w, h) = body.dim_in_pixel();
    let pw = (w as f64 - 96.0 - 12.0 - 28.0).max(10.0);
    let ph = (h as f64 - 58.0 - 24.0 - 30.0).max(10.0);
    let k = ((ex.1 - ex.0) / pw).max((ey.1 - ey.0) / ph).max(1e-9) * 1.1;
    let (cx, cy) = (0.5 * (ex.0 + ex.1), 0.5 * (ey.0 + ey.1));
    let xr = (cx - 0.5 * k * pw)..(cx + 0.5 * k * pw);
    let yr = (cy - 0.5 * k * ph)..(cy + 0.5 * k * ph);
    let mut chart = panel(
        &body,
        "",
        xr,
        yr,
        "sideslip \u{3b2} (deg)",
        "angle of attack \u{3b1} (deg)",
    )?;
    chart.draw_series(LineSeries::new(curve, stroke(style::FIT, style::CURVE_W)))?;
    chart.draw_series(
        meas.iter()
            .map(|&p| Circle::new(p, style::POINT_R, fill(style::MEASURED))),
    )?;
    if let Some(s) = d.stations.first() {
        let p = (s.model.beta_rad * deg, s.model.alpha_rad * deg);
        chart.draw_series(std::iter::once(Circle::new(
            p,
            10,
            stroke(style::SECONDARY, 3),
        )))?;
    }
    Ok(())
}

fn swerve<DB: DrawingBackend>(d: &ReportData, area: &Area<DB>, title: &str) -> Result<(), DrawError>
where
    DB::ErrorType: 'static,
{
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

/// A speed from consecutive stations with measured X: `Δs/Δt` measured and fitted.
#[derive(Debug, Clone, Copy)]
struct SpeedPoint {
    /// Midpoint X, m.
    x_m: f64,
    /// Measured Δs/Δt, m/s.
    measured: f64,
    /// Fitted Δs/Δt over the same interval, m/s.
    fitted: f64,
    /// 1σ of the measured value, m/s.
    sigma: f64,
}

/// Finite-difference speeds between consecutive stations with measured X (and Y, Z when both
/// stations have them); the σ is that of ΔX (the lateral terms enter at second order).
fn measured_speeds(d: &ReportData) -> Vec<SpeedPoint> {
    let mut out = Vec::new();
    for w in d.stations.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        let dt = b.obs.t_s - a.obs.t_s;
        let (Some(xa), Some(xb)) = (a.obs.get(Channel::X), b.obs.get(Channel::X)) else {
            continue;
        };
        if dt <= 0.0 {
            continue;
        }
        let mut ds2 = (xb - xa).powi(2);
        let mut dm2 = (b.model.position_m[0] - a.model.position_m[0]).powi(2);
        for c in [Channel::Y, Channel::Z] {
            if let (Some(p), Some(q)) = (a.obs.get(c), b.obs.get(c)) {
                ds2 += (q - p).powi(2);
                let i = c.index();
                dm2 += (b.model.position_m[i] - a.model.position_m[i]).powi(2);
            }
        }
        let var = a.obs.sigma[0].powi(2) + b.obs.sigma[0].powi(2);
        out.push(SpeedPoint {
            x_m: 0.5 * (xa + xb),
            measured: ds2.sqrt() / dt,
            fitted: dm2.sqrt() / dt,
            sigma: var.sqrt() / dt,
        });
    }
    out
}

fn velocity<DB: DrawingBackend>(
    d: &ReportData,
    area: &Area<DB>,
    title: &str,
) -> Result<(), DrawError>
where
    DB::ErrorType: 'static,
{
    let meas = measured_speeds(d);
    let mut keys = vec![(Key::Line(style::FIT), "fitted".to_string())];
    if !meas.is_empty() {
        keys.push((
            Key::PointBar(style::MEASURED),
            "\u{394}s/\u{394}t of measured positions \u{b1}1\u{3c3}".to_string(),
        ));
    }
    let body = frame(area, title, &keys)?;
    let panels = body.split_evenly((3, 1));
    let xs = || d.dense.samples.iter().map(|s| s.position_m[0]);
    let xr = padded(extent(xs().chain(meas.iter().map(|m| m.x_m))), 0.02);
    let xl = "downrange distance X (m)";
    let vr = padded(
        extent(
            d.dense
                .samples
                .iter()
                .map(|s| s.speed_m_s)
                .chain(meas.iter().map(|m| m.measured)),
        ),
        0.06,
    );
    let mut chart = panel(&panels[0], "Air speed V", xr.clone(), vr, xl, "V (m/s)")?;
    chart.draw_series(LineSeries::new(
        d.dense
            .samples
            .iter()
            .map(|s| (s.position_m[0], s.speed_m_s)),
        stroke(style::FIT, style::CURVE_W),
    ))?;
    chart.draw_series(
        meas.iter()
            .map(|m| Circle::new((m.x_m, m.measured), style::POINT_R, fill(style::MEASURED))),
    )?;

    // Speed residual: what the drag fit has to explain, at the scale of the position noise.
    if meas.is_empty() {
        note(
            &panels[1],
            "Speed residual",
            "X not measured at consecutive stations",
        )?;
    } else {
        let half = meas
            .iter()
            .map(|m| (m.measured - m.fitted).abs() + m.sigma)
            .fold(0.0, f64::max)
            * 1.1;
        let half = half.max(1e-6);
        let mut chart = panel(
            &panels[1],
            "Speed residual: measured \u{2212} fitted \u{394}s/\u{394}t",
            xr.clone(),
            -half..half,
            xl,
            "\u{394}V (m/s)",
        )?;
        chart.draw_series(LineSeries::new(
            [(xr.start, 0.0), (xr.end, 0.0)],
            stroke(style::FIT, style::CURVE_W),
        ))?;
        chart.draw_series(meas.iter().map(|m| {
            let r = m.measured - m.fitted;
            ErrorBar::new_vertical(
                m.x_m,
                r - m.sigma,
                r,
                r + m.sigma,
                stroke(style::SIGMA_BAR, 1),
                8,
            )
        }))?;
        chart.draw_series(meas.iter().map(|m| {
            Circle::new(
                (m.x_m, m.measured - m.fitted),
                style::POINT_R,
                fill(style::MEASURED),
            )
        }))?;
    }

    let mr = padded(extent(d.dense.samples.iter().map(|s| s.mach)), 0.06);
    let mut chart = panel(&panels[2], "Mach number", xr, mr, xl, "M")?;
    chart.draw_series(LineSeries::new(
        d.dense.samples.iter().map(|s| (s.position_m[0], s.mach)),
        stroke(style::FIT, style::CURVE_W),
    ))?;
    Ok(())
}

fn residuals<DB: DrawingBackend>(
    d: &ReportData,
    area: &Area<DB>,
    title: &str,
) -> Result<(), DrawError>
where
    DB::ErrorType: 'static,
{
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
                let rej = super::data::channel_listed(&s.rejected, None, ch)
                    || super::data::channel_listed(&d.fit.rejected, Some(&s.station), ch);
                Some((
                    (k + 1) as f64,
                    v,
                    super::data::channel_listed(&s.flagged, None, ch),
                    rej,
                ))
            })
            .collect();
        if pts.is_empty() {
            note(a, name, "not measured")?;
            continue;
        }
        let caption = match r {
            Some(r) => format!("{name}: rms {}", sig(r, 3, unit)),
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

/// A value with `digits` significant digits and a unit.
fn sig(v: f64, digits: usize, unit: &str) -> String {
    let mag = if v == 0.0 {
        0
    } else {
        v.abs().log10().floor() as i32
    };
    let decimals = (digits as i32 - 1 - mag).max(0) as usize;
    format!("{v:.decimals$} {unit}")
}

fn coefficient_title(c: Coefficient) -> &'static str {
    match c {
        Coefficient::Cm => "Cm: pitching moment",
        Coefficient::Cmqs => "Cmqs: pitch-damping sum Cmq + Cm\u{3b1}dot",
        Coefficient::CA => "CA: axial force",
        Coefficient::CN => "CN: normal force",
        Coefficient::Clp => "Clp: roll damping",
        Coefficient::Cl0 => "Cl0: roll-driving moment",
        Coefficient::Cnp => "Cnp: Magnus moment",
    }
}

fn coefficients<DB: DrawingBackend>(
    d: &ReportData,
    area: &Area<DB>,
    title: &str,
) -> Result<(), DrawError>
where
    DB::ErrorType: 'static,
{
    let keys = vec![
        (
            Key::Line(style::FIT),
            "fitted, \u{3b1}_t range of the shot".to_string(),
        ),
        (Key::Dashed(style::FIT), "extrapolated".to_string()),
        (Key::Band(style::FIT_BAND), "\u{b1}1\u{3c3}".to_string()),
    ];
    let body = frame(area, title, &keys)?;
    let panels = body.split_evenly((2, 2));
    for (c, a) in d.curves.iter().zip(&panels) {
        coefficient_panel(d, c, a)?;
    }
    Ok(())
}

fn coefficient_panel<DB: DrawingBackend>(
    d: &ReportData,
    c: &CoefficientCurve,
    area: &Area<DB>,
) -> Result<(), DrawError>
where
    DB::ErrorType: 'static,
{
    let caption = coefficient_title(c.coefficient);
    if c.terms.is_empty() {
        return note(area, caption, "not in the model");
    }
    let a_max = c.alpha_t_deg.last().copied().unwrap_or(1.0);
    let yr = padded(
        extent(
            c.value
                .iter()
                .zip(&c.sigma)
                .flat_map(|(v, s)| [v - s, v + s]),
        ),
        0.15,
    );
    let mut chart = panel(
        area,
        caption,
        0.0..a_max,
        yr.clone(),
        "total angle of attack \u{3b1}_t (deg)",
        c.coefficient.key(),
    )?;
    if c.any_free {
        let mut band: Vec<(f64, f64)> = c
            .alpha_t_deg
            .iter()
            .zip(c.value.iter().zip(&c.sigma))
            .map(|(&a, (v, s))| (a, v + s))
            .collect();
        band.extend(
            c.alpha_t_deg
                .iter()
                .zip(c.value.iter().zip(&c.sigma))
                .rev()
                .map(|(&a, (v, s))| (a, v - s)),
        );
        chart.draw_series(std::iter::once(Polygon::new(band, fill(style::FIT_BAND))))?;
    }
    let [lo, hi] = d.alpha_t_covered_deg;
    let pts: Vec<(f64, f64)> = c
        .alpha_t_deg
        .iter()
        .copied()
        .zip(c.value.iter().copied())
        .collect();
    let inside: Vec<(f64, f64)> = pts
        .iter()
        .copied()
        .filter(|p| p.0 >= lo && p.0 <= hi)
        .collect();
    let below: Vec<(f64, f64)> = pts.iter().copied().filter(|p| p.0 <= lo).collect();
    let above: Vec<(f64, f64)> = pts.iter().copied().filter(|p| p.0 >= hi).collect();
    for seg in [below, above] {
        if seg.len() >= 2 {
            chart.draw_series(DashedLineSeries::new(
                seg,
                10,
                7,
                stroke(style::FIT, style::CURVE_W),
            ))?;
        }
    }
    chart.draw_series(LineSeries::new(
        inside,
        stroke(style::FIT, style::CURVE_W + 1),
    ))?;
    // The terms, in the upper-left corner of the plotting area.
    let mut note_text = format!("terms: {}", c.terms.join(", "));
    if !c.any_free {
        note_text.push_str(" (held)");
    }
    // In the left corner away from the curve's start.
    let start_high = c
        .value
        .first()
        .is_some_and(|v| *v > 0.5 * (yr.start + yr.end));
    let span = yr.end - yr.start;
    let (y, v) = if start_high {
        (yr.start + 0.03 * span, VPos::Bottom)
    } else {
        (yr.end - 0.03 * span, VPos::Top)
    };
    chart.draw_series(std::iter::once(Text::new(
        note_text,
        (a_max * 0.02, y),
        text_style(style::TICK_PX, &style::MUTED, HPos::Left, v),
    )))?;
    Ok(())
}

fn correlation<DB: DrawingBackend>(
    d: &ReportData,
    area: &Area<DB>,
    title: &str,
) -> Result<(), DrawError>
where
    DB::ErrorType: 'static,
{
    let body = frame(area, title, &[])?;
    let names = &d.fit.correlation.names;
    let m = &d.fit.correlation.matrix;
    let n = names.len();
    if n == 0 {
        return note(&body, "", "no correlation matrix (no free parameters)");
    }
    let (w, h) = body.dim_in_pixel();
    let lf: TextStyle = font(style::TICK_PX).into();
    let mut label_w = 0i32;
    for s in names {
        label_w = label_w.max(body.estimate_text_size(s, &lf)?.0 as i32);
    }
    let left = MARGIN + label_w + 10;
    let bar_w = 120;
    let bottom = label_w + 20;
    let cell = ((w as i32 - left - bar_w - MARGIN) / n as i32)
        .min((h as i32 - bottom - 10) / n as i32)
        .max(4);
    let top = 4;
    for i in 0..n {
        for j in 0..n {
            let r = m
                .get(i)
                .and_then(|row| row.get(j))
                .copied()
                .unwrap_or(f64::NAN);
            let (x0, y0) = (left + j as i32 * cell, top + i as i32 * cell);
            body.draw(&Rectangle::new(
                [(x0, y0), (x0 + cell, y0 + cell)],
                fill(style::diverging(r)),
            ))?;
            if cell >= 26 && r.is_finite() {
                let c = if r.abs() > 0.6 {
                    &style::PAPER
                } else {
                    &style::INK
                };
                let px = (style::NOTE_PX).min(cell as f64 * 0.42);
                body.draw(&Text::new(
                    format!("{r:.2}"),
                    (x0 + cell / 2, y0 + cell / 2),
                    font(px).color(c).pos(Pos::new(HPos::Center, VPos::Center)),
                ))?;
            }
        }
    }
    // Cell borders, opaque light grey.
    for k in 0..=n as i32 {
        let p = k * cell;
        body.draw(&PathElement::new(
            vec![(left, top + p), (left + n as i32 * cell, top + p)],
            stroke(style::GRID_BOLD, 1),
        ))?;
        body.draw(&PathElement::new(
            vec![(left + p, top), (left + p, top + n as i32 * cell)],
            stroke(style::GRID_BOLD, 1),
        ))?;
    }
    for (i, s) in names.iter().enumerate() {
        let c = i as i32 * cell + cell / 2;
        body.draw(&Text::new(
            s.clone(),
            (left - 8, top + c),
            text_style(style::TICK_PX, &style::INK, HPos::Right, VPos::Center),
        ))?;
        body.draw(&Text::new(
            s.clone(),
            (left + c, top + n as i32 * cell + 8),
            font(style::TICK_PX)
                .color(&style::INK)
                .transform(FontTransform::Rotate270)
                .pos(Pos::new(HPos::Right, VPos::Center)),
        ))?;
    }
    // Colour bar.
    let bx = left + n as i32 * cell + 30;
    let bh = (n as i32 * cell).min(600);
    let steps = 100;
    for k in 0..steps {
        let r = 1.0 - 2.0 * (k as f64 + 0.5) / steps as f64;
        let y0 = top + k * bh / steps;
        let y1 = top + (k + 1) * bh / steps;
        body.draw(&Rectangle::new(
            [(bx, y0), (bx + 24, y1)],
            fill(style::diverging(r)),
        ))?;
    }
    body.draw(&Rectangle::new(
        [(bx, top), (bx + 24, top + bh)],
        stroke(style::INK, 1),
    ))?;
    for (k, label) in ["+1", "0", "-1"].iter().enumerate() {
        body.draw(&Text::new(
            label.to_string(),
            (bx + 32, top + k as i32 * bh / 2),
            text_style(style::TICK_PX, &style::INK, HPos::Left, VPos::Center),
        ))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_labels_trim_and_keep_steps() {
        let f = tick_formatter(&(0.0..2.0));
        assert_eq!(f(&0.25), "0.25");
        assert_eq!(f(&0.5), "0.5");
        assert_eq!(f(&1.0), "1");
        assert_eq!(f(&-0.0), "0");
        let g = tick_formatter(&(0.0..200.0));
        assert_eq!(g(&50.0), "50");
    }

    #[test]
    fn significant_digits() {
        assert_eq!(sig(0.41234, 3, "mm"), "0.412 mm");
        assert_eq!(sig(12.3456, 3, "deg"), "12.3 deg");
    }
}
