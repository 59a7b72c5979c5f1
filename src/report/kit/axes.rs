//! Axes: value ranges, tick labels and the one panel style (caption, labelled axes, opaque grid)
//! of every figure, over any plotters backend.

use super::style::{self, bold, font};
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::ops::Range;

/// A drawing area of any backend.
pub type Area<DB> = DrawingArea<DB, Shift>;
/// A plotters backend whose error type is `'static`, as plotters' series and the conversion of
/// its errors into [`DrawError`] need.
pub trait Backend: DrawingBackend<ErrorType: 'static> {}

impl<B: DrawingBackend<ErrorType: 'static>> Backend for B {}

/// What drawing returns.
pub type Drawn = Result<(), DrawError>;

/// A chart over coordinates `X` × `Y`.
pub type ChartOver<'a, DB, X, Y> = ChartContext<'a, DB, Cartesian2d<X, Y>>;
/// A chart with f64 axes.
pub type Chart<'a, DB> = ChartOver<'a, DB, RangedCoordf64, RangedCoordf64>;

/// A drawing failure (backend or font), in words.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct DrawError(pub String);

impl<E: std::error::Error + Send + Sync> From<DrawingAreaErrorKind<E>> for DrawError {
    fn from(e: DrawingAreaErrorKind<E>) -> Self {
        DrawError(e.to_string())
    }
}

/// Finite `[min, max]` of values, if any.
pub fn extent(values: impl IntoIterator<Item = f64>) -> Option<(f64, f64)> {
    values
        .into_iter()
        .filter(|v| v.is_finite())
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
}

/// `[lo, hi]` widened by `frac` of the span each side (and opened up when degenerate).
pub fn padded(e: Option<(f64, f64)>, frac: f64) -> Range<f64> {
    let (lo, hi) = e.unwrap_or((0.0, 1.0));
    let span = hi - lo;
    if span <= 1e-12 * lo.abs().max(hi.abs()).max(1e-300) {
        let h = (lo.abs() * 0.05).max(1e-6);
        return (lo - h)..(hi + h);
    }
    (lo - frac * span)..(hi + frac * span)
}

/// Tick label: enough decimals for the tick step, trailing zeros trimmed, ASCII minus.
pub fn tick_formatter(range: &Range<f64>) -> impl Fn(&f64) -> String {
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
pub fn panel<'a, DB: DrawingBackend>(
    area: &'a Area<DB>,
    caption: &str,
    x: Range<f64>,
    y: Range<f64>,
    x_label: &str,
    y_label: &str,
) -> Result<Chart<'a, DB>, DrawError> {
    let fx = tick_formatter(&x);
    let fy = tick_formatter(&y);
    let mut chart = panel_frame(area, caption, x, y)?;
    panel_mesh(&mut chart, (x_label, y_label), &fx, &fy)?;
    Ok(chart)
}

/// The chart of a [`panel`] before its grid, over any coordinates (e.g. a reversed axis): the
/// panel's margins, label areas and caption. Whatever must lie behind the grid is drawn next, then
/// [`panel_mesh`].
pub fn panel_frame<'a, DB: DrawingBackend, X: AsRangedCoord, Y: AsRangedCoord>(
    area: &'a Area<DB>,
    caption: &str,
    x: X,
    y: Y,
) -> Result<ChartOver<'a, DB, X::CoordDescType, Y::CoordDescType>, DrawError> {
    let mut b = ChartBuilder::on(area);
    b.margin(12)
        .margin_right(28)
        .x_label_area_size(58)
        .y_label_area_size(96);
    if !caption.is_empty() {
        b.caption(caption, bold(style::PANEL_TITLE_PX));
    }
    Ok(b.build_cartesian_2d(x, y)?)
}

/// The grid, axes and labels of a [`panel`] on a chart from [`panel_frame`], the ticks labelled by
/// `fx` and `fy`.
pub fn panel_mesh<DB, X, Y>(
    chart: &mut ChartOver<'_, DB, X, Y>,
    (x_label, y_label): (&str, &str),
    fx: &dyn Fn(&X::ValueType) -> String,
    fy: &dyn Fn(&Y::ValueType) -> String,
) -> Drawn
where
    DB: DrawingBackend,
    X: Ranged + ValueFormatter<X::ValueType>,
    Y: Ranged + ValueFormatter<Y::ValueType>,
{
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
        .x_label_formatter(fx)
        .y_label_formatter(fy)
        .draw()?;
    Ok(())
}

/// The legend of a chart's labelled series, upper right, in the house style (opaque paper, light
/// border, tick-size text).
pub fn series_legend<'a, DB, CT>(chart: &mut ChartContext<'a, DB, CT>) -> Result<(), String>
where
    DB: DrawingBackend + 'a,
    CT: plotters::coord::CoordTranslate,
{
    chart
        .configure_series_labels()
        .background_style(style::PAPER)
        .border_style(style::GRID_BOLD)
        .label_font(font(style::TICK_PX))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(|e| e.to_string())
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
}
