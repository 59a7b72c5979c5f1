//! The frame of every figure: a title strip and one legend strip above the panels (legends never
//! cover data), the legend keys and point markers, and a centred note for empty panels.

use super::axes::{Area, Backend, Chart, DrawError, Drawn};
use super::style::{self, bold, fill, font, stroke};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// Margin of the title and legend strips, px.
pub const MARGIN: i32 = 18;
/// Height of the title strip, px.
pub const TITLE_H: i32 = 44;
/// Height of one legend row, px.
pub const LEGEND_ROW_H: i32 = 30;

/// A marker shape (per-shot styles of the campaign figures).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Marker {
    /// Filled circle.
    Circle,
    /// Filled triangle.
    Triangle,
    /// Filled square.
    Square,
    /// Cross.
    Cross,
}

/// Colours of numbered series (the shots of the campaign figures, the swept terms of the plan):
/// the Okabe–Ito palette (yellow darkened to read on white), then black.
const SERIES_COLOURS: [RGBColor; 8] = [
    style::FIT,
    style::ENVELOPE,
    style::SECONDARY,
    style::FLAGGED,
    style::REJECTED,
    RGBColor(86, 180, 233),
    RGBColor(180, 160, 0),
    style::MEASURED,
];
/// Their markers, the next one each time the colours repeat.
const SERIES_MARKERS: [Marker; 4] = [
    Marker::Circle,
    Marker::Triangle,
    Marker::Square,
    Marker::Cross,
];

/// Colour and marker of the `i`-th numbered series: eight colours, repeated with another marker
/// shape beyond eight.
pub fn series_style(i: usize) -> (RGBColor, Marker) {
    (
        SERIES_COLOURS[i % SERIES_COLOURS.len()],
        SERIES_MARKERS[(i / SERIES_COLOURS.len()) % SERIES_MARKERS.len()],
    )
}

/// A legend key.
#[derive(Debug, Clone, Copy)]
pub enum Key {
    /// A curve.
    Line(RGBColor),
    /// A dashed curve.
    Dashed(RGBColor),
    /// A point with a grey σ bar.
    PointBar(RGBColor),
    /// A point with a σ bar of its own colour.
    PointOwnBar(RGBColor),
    /// A point.
    Point(RGBColor),
    /// A curve with triangle markers.
    Triangle(RGBColor),
    /// A band.
    Band(RGBColor),
    /// A measured point ringed (flagged outlier).
    Ring(RGBColor),
    /// A measured point crossed (rejected outlier).
    Cross(RGBColor),
    /// A group-fit square with both bars; hollow or filled.
    Group(bool),
    /// A curve with a marker.
    LineMarker(RGBColor, Marker),
}

/// A text style of the figure font.
pub fn text_style(px: f64, c: &'static RGBColor, h: HPos, v: VPos) -> TextStyle<'static> {
    font(px).color(c).pos(Pos::new(h, v))
}

/// Title and legend strips; returns the area left for the panels.
pub fn frame<DB: DrawingBackend>(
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

/// Draw one legend key with its left end at `x`, centred on `y`.
pub fn draw_key<DB: DrawingBackend>(area: &Area<DB>, k: Key, (x, y): (i32, i32)) -> Drawn {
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
        Key::PointOwnBar(c) => {
            area.draw(&PathElement::new(
                vec![(mid.0, y - 10), (mid.0, y + 10)],
                stroke(c, 1),
            ))?;
            area.draw(&Circle::new(mid, style::POINT_R, fill(c)))?;
        }
        Key::Group(hollow) => {
            area.draw(&PathElement::new(
                vec![(x, y), (x + 36, y)],
                stroke(style::INK, 2),
            ))?;
            area.draw(&PathElement::new(
                vec![(mid.0, y - 11), (mid.0, y + 11)],
                stroke(style::INK, 2),
            ))?;
            group_marker(area, mid, hollow)?;
        }
        Key::LineMarker(c, m) => {
            area.draw(&PathElement::new(vec![(x, y), (x + 36, y)], stroke(c, 2)))?;
            marker(area, m, mid, c, style::POINT_R as i32)?;
        }
    }
    Ok(())
}

/// A marker of shape `m` and radius `r` at pixel `p`.
pub fn marker<DB: DrawingBackend>(
    area: &Area<DB>,
    m: Marker,
    p: (i32, i32),
    c: RGBColor,
    r: i32,
) -> Drawn {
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

/// The square marker of a group fit at pixel `p`; hollow or filled.
pub fn group_marker<DB: DrawingBackend>(area: &Area<DB>, p: (i32, i32), hollow: bool) -> Drawn {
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

/// A marker of shape `m` and radius `r` px at data point `at` of a chart.
pub fn chart_marker<DB: Backend>(
    chart: &mut Chart<DB>,
    at: (f64, f64),
    c: RGBColor,
    m: Marker,
    r: i32,
) -> Drawn {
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

/// A note centred in an area (e.g. "not measured").
pub fn note<DB: DrawingBackend>(area: &Area<DB>, caption: &str, text: &str) -> Drawn {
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
