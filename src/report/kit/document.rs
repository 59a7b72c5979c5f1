//! Text pages as SVG: a small page builder and a flowing document that breaks pages (tables are
//! laid out by [`super::table`], which repeats their headers on each page).
//!
//! Every table cell is placed at its own x (`text-anchor` start or end): SVG collapses runs of
//! spaces, so padding with spaces cannot align columns (measured on this stack: see docs/performance.md, "PDF").
//! Page canvases are [`PAGE_W`] × [`PAGE_H`] user units, the A4 aspect; [`super::pdf`] maps each
//! onto an A4 page (1 unit ≈ 0.595 pt).

use super::style::{self, FONT_FAMILY};
use plotters::style::RGBColor;
use std::fmt::Write as _;

/// Page canvas width, SVG user units.
pub const PAGE_W: f64 = 1000.0;
/// Page canvas height (A4 aspect √2), SVG user units.
pub const PAGE_H: f64 = 1414.0;
/// Left and right margin.
pub const MARGIN_X: f64 = 60.0;
/// Top of the text block (below the running header).
pub const TOP: f64 = 90.0;
/// Bottom of the text block (above the footer).
pub const BOTTOM: f64 = PAGE_H - 80.0;

/// Body text size, units (≈ 10 pt).
pub const BODY: f64 = 17.0;
/// Table text size, units (≈ 8.9 pt).
pub const SMALL: f64 = 15.0;
/// Section heading size.
pub const HEADING: f64 = 25.0;
/// Document title size.
pub const TITLE: f64 = 34.0;
/// Distance between the baselines of a wrapped title, in em of [`TITLE`].
const TITLE_LINE_EM: f64 = 1.15;

/// Horizontal alignment of a text item.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Align {
    /// Start at x.
    Left,
    /// End at x (numbers).
    Right,
    /// Centred on x.
    Centre,
}

/// Escape text for SVG.
pub fn escape(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            _ => o.push(c),
        }
    }
    o
}

fn rgb(c: RGBColor) -> String {
    format!("#{:02x}{:02x}{:02x}", c.0, c.1, c.2)
}

/// SVG elements of a text at baseline `(x, y)`.
pub fn text_element(
    x: f64,
    y: f64,
    px: f64,
    bold: bool,
    align: Align,
    c: RGBColor,
    s: &str,
) -> String {
    let anchor = match align {
        Align::Left => "start",
        Align::Right => "end",
        Align::Centre => "middle",
    };
    format!(
        "<text x=\"{x:.1}\" y=\"{y:.1}\" font-family=\"{FONT_FAMILY}\" font-size=\"{px}\"{} \
         text-anchor=\"{anchor}\" fill=\"{}\">{}</text>\n",
        if bold { " font-weight=\"bold\"" } else { "" },
        rgb(c),
        escape(s)
    )
}

/// One SVG page under construction.
#[derive(Debug, Clone, Default)]
pub struct SvgPage {
    body: String,
}

impl SvgPage {
    /// A text item at baseline `(x, y)`.
    pub fn text(&mut self, x: f64, y: f64, px: f64, bold: bool, align: Align, s: &str) {
        self.body
            .push_str(&text_element(x, y, px, bold, align, style::INK, s));
    }

    /// Muted text.
    pub fn muted(&mut self, x: f64, y: f64, px: f64, align: Align, s: &str) {
        self.body
            .push_str(&text_element(x, y, px, false, align, style::MUTED, s));
    }

    /// A horizontal rule.
    pub fn rule(&mut self, x0: f64, x1: f64, y: f64, c: RGBColor, width: f64) {
        let _ = writeln!(
            self.body,
            "<line x1=\"{x0:.1}\" y1=\"{y:.1}\" x2=\"{x1:.1}\" y2=\"{y:.1}\" stroke=\"{}\" stroke-width=\"{width}\"/>",
            rgb(c)
        );
    }

    /// A filled rectangle.
    pub fn rect(&mut self, x: f64, y: f64, w: f64, h: f64, c: RGBColor) {
        let _ = writeln!(
            self.body,
            "<rect x=\"{x:.1}\" y=\"{y:.1}\" width=\"{w:.1}\" height=\"{h:.1}\" fill=\"{}\"/>",
            rgb(c)
        );
    }

    /// The complete SVG document.
    pub fn finish(self) -> String {
        format!(
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{PAGE_W}\" height=\"{PAGE_H}\" \
             viewBox=\"0 0 {PAGE_W} {PAGE_H}\">\n<rect x=\"0\" y=\"0\" width=\"{PAGE_W}\" \
             height=\"{PAGE_H}\" fill=\"#ffffff\"/>\n{}</svg>\n",
            self.body
        )
    }
}

/// Break text into lines of at most `max_chars` characters at spaces (not no-break spaces).
pub fn wrap(text: &str, max_chars: usize) -> Vec<String> {
    let mut lines = Vec::new();
    let mut line = String::new();
    for word in super::text::words(text) {
        if !line.is_empty() && line.chars().count() + 1 + word.chars().count() > max_chars {
            lines.push(std::mem::take(&mut line));
        }
        if !line.is_empty() {
            line.push(' ');
        }
        line.push_str(word);
    }
    if !line.is_empty() {
        lines.push(line);
    }
    lines
}

/// Characters of DejaVu Sans at `px` that fit in `width` units (average advance of English text
/// ≈ 0.53 em).
pub fn chars_fitting(width: f64, px: f64) -> usize {
    (width / (0.53 * px)).floor().max(10.0) as usize
}

/// A document of flowing text pages, plus pages made elsewhere (figures).
#[derive(Debug, Clone)]
pub struct Document {
    header: String,
    pages: Vec<String>,
    page: Option<SvgPage>,
    pub(super) y: f64,
}

impl Document {
    /// A document whose pages carry `header` (left) in their running header.
    pub fn new(header: &str) -> Self {
        Document {
            header: header.to_string(),
            pages: Vec::new(),
            page: None,
            y: TOP,
        }
    }

    pub(super) fn current(&mut self) -> &mut SvgPage {
        if self.page.is_none() {
            self.page = Some(SvgPage::default());
            self.y = TOP;
        }
        self.page.as_mut().expect("a page")
    }

    /// End the current text page (if it has content).
    pub fn break_page(&mut self) {
        if let Some(p) = self.page.take() {
            self.pages.push(p.finish());
        }
        self.y = TOP;
    }

    /// Start a new page unless `h` more units fit on the current one.
    pub fn ensure(&mut self, h: f64) {
        // A fresh page is never left empty, however tall the item.
        if self.page.is_some() && self.y > TOP && self.y + h > BOTTOM {
            self.break_page();
        }
        self.current();
    }

    /// Vertical space.
    pub fn space(&mut self, h: f64) {
        self.y += h;
    }

    /// The document title.
    /// A title wider than the text block is wrapped (measured) onto further lines.
    pub fn title(&mut self, s: &str) {
        let lines = super::text::wrap_to_width(s, PAGE_W - 2.0 * MARGIN_X, TITLE, true);
        self.ensure(TITLE * (2.0 + TITLE_LINE_EM * (lines.len() - 1) as f64));
        let mut y = self.y + TITLE;
        for (k, line) in lines.iter().enumerate() {
            if k > 0 {
                y += TITLE_LINE_EM * TITLE;
            }
            self.current()
                .text(MARGIN_X, y, TITLE, true, Align::Left, line);
        }
        self.y = y + 0.6 * TITLE;
    }

    /// A section heading with a rule under it.
    pub fn heading(&mut self, s: &str) {
        self.ensure(HEADING * 3.0);
        let y = self.y + HEADING * 1.5;
        let p = self.current();
        p.text(MARGIN_X, y, HEADING, true, Align::Left, s);
        p.rule(MARGIN_X, PAGE_W - MARGIN_X, y + 8.0, style::GRID_BOLD, 1.5);
        self.y = y + 8.0 + 0.5 * BODY;
    }

    /// A wrapped paragraph.
    pub fn paragraph(&mut self, s: &str, px: f64, muted: bool) {
        let max = chars_fitting(PAGE_W - 2.0 * MARGIN_X, px);
        for line in wrap(s, max) {
            self.ensure(px * 1.45);
            let y = self.y + px * 1.2;
            let p = self.current();
            if muted {
                p.muted(MARGIN_X, y, px, Align::Left, &line);
            } else {
                p.text(MARGIN_X, y, px, false, Align::Left, &line);
            }
            self.y += px * 1.45;
        }
    }

    /// Key–value lines: key at the margin, value (wrapped) at `value_x`.
    pub fn key_values<K: AsRef<str>>(&mut self, rows: &[(K, String)], value_x: f64) {
        let max = chars_fitting(PAGE_W - MARGIN_X - value_x, BODY);
        for (k, v) in rows {
            let lines = wrap(v, max);
            let n = lines.len().max(1);
            self.ensure(BODY * 1.5 * n as f64);
            let y0 = self.y + BODY * 1.2;
            let p = self.current();
            p.muted(MARGIN_X, y0, BODY, Align::Left, k.as_ref());
            for (i, l) in lines.iter().enumerate() {
                p.text(
                    value_x,
                    y0 + i as f64 * BODY * 1.35,
                    BODY,
                    false,
                    Align::Left,
                    l,
                );
            }
            self.y += BODY * 1.5 + (n - 1) as f64 * BODY * 1.35;
        }
    }

    /// Append a finished page (e.g. a figure page), after ending the current text page.
    pub fn push_page(&mut self, svg: String) {
        self.break_page();
        self.pages.push(svg);
    }

    /// The pages, each with the running header and a "page k of n" footer.
    pub fn finish(mut self, right_header: &str) -> Vec<String> {
        self.break_page();
        let n = self.pages.len();
        self.pages
            .into_iter()
            .enumerate()
            .map(|(i, svg)| {
                let mut extra = String::new();
                extra.push_str(&text_element(
                    MARGIN_X,
                    50.0,
                    SMALL,
                    false,
                    Align::Left,
                    style::MUTED,
                    &self.header,
                ));
                extra.push_str(&text_element(
                    PAGE_W - MARGIN_X,
                    50.0,
                    SMALL,
                    false,
                    Align::Right,
                    style::MUTED,
                    right_header,
                ));
                extra.push_str(&format!(
                    "<line x1=\"{MARGIN_X}\" y1=\"60\" x2=\"{}\" y2=\"60\" stroke=\"#d6d6d6\" stroke-width=\"1\"/>\n",
                    PAGE_W - MARGIN_X
                ));
                extra.push_str(&text_element(
                    PAGE_W / 2.0,
                    PAGE_H - 40.0,
                    SMALL,
                    false,
                    Align::Centre,
                    style::MUTED,
                    &format!("page {} of {n}", i + 1),
                ));
                match svg.rfind("</svg>") {
                    Some(k) => format!("{}{}{}", &svg[..k], extra, &svg[k..]),
                    None => svg,
                }
            })
            .collect()
    }
}

/// Append a figure caption ("Figure N. …"), wrapped to `width`, to a page SVG below a figure whose
/// bottom is at `y_top`, just before the closing `</svg>`.
pub fn append_caption(svg: &mut String, caption: &str, y_top: f64, width: f64) {
    let mut extra = String::new();
    let mut y = y_top + 40.0;
    for line in wrap(caption, chars_fitting(width, BODY)) {
        extra.push_str(&text_element(
            MARGIN_X,
            y,
            BODY,
            false,
            Align::Left,
            style::INK,
            &line,
        ));
        y += BODY * 1.4;
    }
    let k = svg.rfind("</svg>").unwrap_or(svg.len());
    svg.insert_str(k, &extra);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrapping_keeps_words() {
        assert_eq!(wrap("aa bb cc", 5), vec!["aa bb", "cc"]);
        // A no-break space joins its neighbours into one word.
        assert_eq!(wrap("aa b\u{a0}c", 4), vec!["aa", "b\u{a0}c"]);
        assert_eq!(
            super::super::text::wrap_to_width("aa b\u{a0}c", 1e9, 12.0, false),
            vec!["aa b\u{a0}c"]
        );
        assert_eq!(escape("a<b & \"c\""), "a&lt;b &amp; &quot;c&quot;");
    }
}
