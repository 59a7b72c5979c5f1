//! Tables on text pages: cells, columns and the one table layout of every report.
//!
//! Columns are placed by their anchor x (start of left-aligned text, end of right-aligned
//! text). The layout measures every cell ([`super::text::text_width`]) and gives each column
//! the room up to its neighbours, less a gap of [`GAP_EM`]: between two left-aligned columns the
//! room ends at the next anchor, between two right-aligned ones it starts at the previous anchor,
//! and a left-aligned column followed by a right-aligned one share the space between their
//! anchors in proportion to their widest cells. A cell wider than its room is wrapped onto
//! further lines of its row (inside a word only when the word alone is too wide), so no cell is
//! drawn over its neighbour; a table whose cells all fit is drawn exactly as a one-line-per-row
//! table.

use super::document::{Align, Document, BOTTOM, MARGIN_X, PAGE_W, TOP};
use super::style;
use super::text::{text_width, wrap_to_width};
use plotters::style::RGBColor;

/// Smallest gap between the text of neighbouring columns, in em of the table text: about a
/// space, enough to read as a column break (the unkerned widths measured are, if anything, wider
/// than the kerned text drawn).
pub const GAP_EM: f64 = 0.3;
/// Distance between the baselines of the wrapped lines of a cell, in em.
pub const LINE_EM: f64 = 1.2;
/// Height of a one-line row, in em.
const ROW_EM: f64 = 1.45;
/// Tint of every second row.
const ROW_TINT: RGBColor = RGBColor(245, 245, 245);

/// A table cell: text at the column's anchor and an optional mark just right of it (so that marks
/// such as `*` do not shift right-aligned numbers).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Cell {
    /// The text.
    pub text: String,
    /// A mark after the text (may be empty).
    pub mark: String,
}

impl Cell {
    /// A cell with a mark.
    pub fn marked(text: impl Into<String>, mark: impl Into<String>) -> Self {
        Cell {
            text: text.into(),
            mark: mark.into(),
        }
    }
}

impl From<String> for Cell {
    fn from(text: String) -> Self {
        Cell {
            text,
            mark: String::new(),
        }
    }
}

impl From<&str> for Cell {
    fn from(text: &str) -> Self {
        Cell::from(text.to_string())
    }
}

/// A table column: header, x of its anchor, alignment.
#[derive(Debug, Clone)]
pub struct Column {
    /// Header text.
    pub header: String,
    /// x of the anchor, units.
    pub x: f64,
    /// Alignment of header and cells.
    pub align: Align,
}

impl Column {
    /// A column.
    pub fn new(header: &str, x: f64, align: Align) -> Self {
        Column {
            header: header.to_string(),
            x,
            align,
        }
    }
}

/// The horizontal room of each column: `(lo, hi)` in page units, the anchor inside it.
fn column_room(cols: &[Column], natural: &[f64], px: f64) -> Vec<(f64, f64)> {
    let gap = GAP_EM * px;
    let n = cols.len();
    // Boundary between columns i and i + 1 (the middle of the gap between them).
    let boundary = |i: usize| -> f64 {
        let (a, b) = (&cols[i], &cols[i + 1]);
        match (a.align, b.align) {
            (Align::Left, Align::Left) | (Align::Centre, Align::Left) => b.x - gap / 2.0,
            (Align::Right, Align::Right) | (Align::Right, Align::Centre) => a.x + gap / 2.0,
            (Align::Right, Align::Left) | (Align::Centre, Align::Centre) => (a.x + b.x) / 2.0,
            (Align::Left, Align::Right)
            | (Align::Left, Align::Centre)
            | (Align::Centre, Align::Right) => {
                let span = (b.x - a.x).max(0.0);
                let (wa, wb) = (natural[i], natural[i + 1]);
                if wa + wb + gap <= span {
                    a.x + wa + gap / 2.0 + (span - wa - wb - gap) / 2.0
                } else if wa + wb > 0.0 {
                    a.x + (span - gap).max(0.0) * wa / (wa + wb) + gap / 2.0
                } else {
                    a.x + span / 2.0
                }
            }
        }
    };
    (0..n)
        .map(|i| {
            let lo = if i == 0 {
                MARGIN_X
            } else {
                boundary(i - 1) + gap / 2.0
            };
            let hi = if i + 1 == n {
                PAGE_W - MARGIN_X
            } else {
                boundary(i) - gap / 2.0
            };
            (lo, hi)
        })
        .collect()
}

/// Width available to the text of a column anchored at `x` with room `(lo, hi)`.
fn usable(col: &Column, (lo, hi): (f64, f64)) -> f64 {
    match col.align {
        Align::Left => hi - col.x,
        Align::Right => col.x - lo,
        Align::Centre => 2.0 * (col.x - lo).min(hi - col.x),
    }
    .max(0.0)
}

/// The lines of every cell of a row (header or body) in their columns' widths.
fn lay_row(texts: &[&str], widths: &[f64], px: f64, bold: bool) -> Vec<Vec<String>> {
    texts
        .iter()
        .zip(widths)
        .map(|(t, &w)| {
            if text_width(t, px, bold) <= w {
                vec![t.to_string()]
            } else {
                wrap_to_width(t, w, px, bold)
            }
        })
        .collect()
}

/// Number of lines of the tallest cell of a laid-out row.
fn row_lines(cells: &[Vec<String>]) -> usize {
    cells.iter().map(Vec::len).max().unwrap_or(1).max(1)
}

/// A laid-out table: the lines of each header and body cell.
struct Layout {
    header: Vec<Vec<String>>,
    rows: Vec<Vec<Vec<String>>>,
}

impl Layout {
    fn new(cols: &[Column], rows: &[Vec<Cell>], px: f64) -> Self {
        let natural: Vec<f64> = cols
            .iter()
            .enumerate()
            .map(|(i, c)| {
                rows.iter()
                    .filter_map(|r| r.get(i))
                    .map(|cell| text_width(&cell.text, px, false))
                    .fold(text_width(&c.header, px, true), f64::max)
            })
            .collect();
        let room = column_room(cols, &natural, px);
        let widths: Vec<f64> = cols.iter().zip(&room).map(|(c, &r)| usable(c, r)).collect();
        let headers: Vec<&str> = cols.iter().map(|c| c.header.as_str()).collect();
        Layout {
            header: lay_row(&headers, &widths, px, true),
            rows: rows
                .iter()
                .map(|r| {
                    let texts: Vec<&str> = r.iter().map(|c| c.text.as_str()).collect();
                    lay_row(&texts, &widths[..texts.len().min(widths.len())], px, false)
                })
                .collect(),
        }
    }

    /// Lines beyond the first, over the header and all rows.
    fn extra_lines(&self) -> usize {
        std::iter::once(&self.header)
            .chain(&self.rows)
            .map(|r| row_lines(r) - 1)
            .sum()
    }
}

impl Document {
    /// Height of a table of `rows` one-line rows at `px` (header and closing rule included).
    pub fn table_height(rows: usize, px: f64) -> f64 {
        px * ROW_EM * (rows + 1) as f64 + px * 1.0
    }

    /// A table; cells too wide for their column wrap within their row (see the module doc), and
    /// the header is repeated on each page the table spans. Rows alternate a light tint. A table
    /// that fits on a page is not split: it starts on a new page when the current one is too full.
    pub fn table(&mut self, cols: &[Column], rows: &[Vec<Cell>], px: f64) {
        let layout = Layout::new(cols, rows, px);
        let row_h = px * ROW_EM;
        let line_h = px * LINE_EM;
        let whole = Self::table_height(rows.len(), px) + layout.extra_lines() as f64 * line_h;
        if whole <= BOTTOM - TOP {
            self.ensure(whole);
        }
        let header = |doc: &mut Document| {
            let y = doc.y + px * 1.2;
            let extra = (row_lines(&layout.header) - 1) as f64 * line_h;
            let p = doc.current();
            for (c, lines) in cols.iter().zip(&layout.header) {
                for (k, l) in lines.iter().enumerate() {
                    p.text(c.x, y + k as f64 * line_h, px, true, c.align, l);
                }
            }
            p.rule(
                MARGIN_X,
                PAGE_W - MARGIN_X,
                y + extra + px * 0.45,
                style::INK,
                1.0,
            );
            doc.y += row_h + extra + px * 0.2;
        };
        self.ensure(row_h * 3.0);
        header(self);
        for (i, (r, lines)) in rows.iter().zip(&layout.rows).enumerate() {
            let h = row_h + (row_lines(lines) - 1) as f64 * line_h;
            if self.y + h > BOTTOM {
                self.break_page();
                self.current();
                header(self);
            }
            let y = self.y + px * 1.15;
            let top = self.y;
            let p = self.current();
            if i % 2 == 1 {
                p.rect(
                    MARGIN_X,
                    top + 0.5,
                    PAGE_W - 2.0 * MARGIN_X,
                    h - 1.0,
                    ROW_TINT,
                );
            }
            for ((c, cell), cell_lines) in cols.iter().zip(r).zip(lines) {
                for (k, l) in cell_lines.iter().enumerate() {
                    p.text(c.x, y + k as f64 * line_h, px, false, c.align, l);
                }
                if !cell.mark.is_empty() {
                    p.text(c.x + 2.0, y, px, true, Align::Left, &cell.mark);
                }
            }
            self.y += h;
        }
        let y = self.y + 2.0;
        self.current()
            .rule(MARGIN_X, PAGE_W - MARGIN_X, y, style::INK, 1.0);
        self.y += px * 0.8;
    }
}
