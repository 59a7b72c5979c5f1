//! Tables on text pages: cells, columns and the one table layout of every report.

use super::document::{Align, Document, BOTTOM, MARGIN_X, PAGE_W, TOP};
use super::style;
use plotters::style::RGBColor;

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

impl Document {
    /// Height of a table of `rows` rows at `px` (header and closing rule included).
    pub fn table_height(rows: usize, px: f64) -> f64 {
        px * 1.45 * (rows + 1) as f64 + px * 1.0
    }

    /// A table; the header is repeated on each page it spans. Rows alternate a light tint. A table
    /// that fits on a page is not split: it starts on a new page when the current one is too full.
    pub fn table(&mut self, cols: &[Column], rows: &[Vec<Cell>], px: f64) {
        let row_h = px * 1.45;
        let whole = Self::table_height(rows.len(), px);
        if whole <= BOTTOM - TOP {
            self.ensure(whole);
        }
        let header = |doc: &mut Document| {
            let y = doc.y + px * 1.2;
            let p = doc.current();
            for c in cols {
                p.text(c.x, y, px, true, c.align, &c.header);
            }
            p.rule(MARGIN_X, PAGE_W - MARGIN_X, y + px * 0.45, style::INK, 1.0);
            doc.y += row_h + px * 0.2;
        };
        self.ensure(row_h * 3.0);
        header(self);
        for (i, r) in rows.iter().enumerate() {
            if self.y + row_h > BOTTOM {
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
                    row_h - 1.0,
                    RGBColor(245, 245, 245),
                );
            }
            for (c, cell) in cols.iter().zip(r) {
                p.text(c.x, y, px, false, c.align, &cell.text);
                if !cell.mark.is_empty() {
                    p.text(c.x + 2.0, y, px, true, Align::Left, &cell.mark);
                }
            }
            self.y += row_h;
        }
        let y = self.y + 2.0;
        self.current()
            .rule(MARGIN_X, PAGE_W - MARGIN_X, y, style::INK, 1.0);
        self.y += px * 0.8;
    }
}
