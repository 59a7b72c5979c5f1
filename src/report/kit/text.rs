//! Text measurement with the advance widths of the embedded DejaVu faces ([`style::FONT_REGULAR`],
//! [`style::FONT_BOLD`], read with ttf-parser), so that tables and titles are laid out before they
//! are drawn; and line breaking to a measured width.
//!
//! Kerning is not applied (the PDF's text layout may kern): widths are those of the unkerned
//! advances, which for DejaVu Sans differ from the kerned ones by well under the column gap of
//! [`super::table`].

use super::style;
use std::sync::OnceLock;

/// Advance, in em, of a character the face has no glyph for (about that of a digit).
const MISSING_GLYPH_EM: f64 = 0.6;

/// The parsed regular or bold face.
fn face(bold: bool) -> Option<&'static ttf_parser::Face<'static>> {
    static REGULAR: OnceLock<Option<ttf_parser::Face<'static>>> = OnceLock::new();
    static BOLD: OnceLock<Option<ttf_parser::Face<'static>>> = OnceLock::new();
    let (cell, data) = if bold {
        (&BOLD, style::FONT_BOLD)
    } else {
        (&REGULAR, style::FONT_REGULAR)
    };
    cell.get_or_init(|| ttf_parser::Face::parse(data, 0).ok())
        .as_ref()
}

/// Width of `s` set at `px` units, in the same units.
pub fn text_width(s: &str, px: f64, bold: bool) -> f64 {
    let Some(f) = face(bold) else {
        // Not reached with the embedded fonts; a generous estimate keeps layouts apart.
        return s.chars().count() as f64 * MISSING_GLYPH_EM * px;
    };
    let upem = f64::from(f.units_per_em());
    let units: f64 = s
        .chars()
        .map(|c| {
            f.glyph_index(c)
                .and_then(|g| f.glyph_hor_advance(g))
                .map_or(MISSING_GLYPH_EM * upem, f64::from)
        })
        .sum();
    units * px / upem
}

/// The words of `text` for line breaking: split at white space except the no-break space
/// U+00A0, which keeps `z = 1.5` (written with it) on one line.
pub fn words(text: &str) -> impl Iterator<Item = &str> {
    text.split(|c: char| c.is_whitespace() && c != '\u{a0}')
        .filter(|w| !w.is_empty())
}

/// Break `text` into lines no wider than `width` at `px`: at spaces (not no-break spaces), and
/// inside a word only where the word alone is wider than `width`.
pub fn wrap_to_width(text: &str, width: f64, px: f64, bold: bool) -> Vec<String> {
    let fits = |s: &str| text_width(s, px, bold) <= width;
    let mut lines = Vec::new();
    let mut line = String::new();
    for word in words(text) {
        let joined = if line.is_empty() {
            word.to_string()
        } else {
            format!("{line} {word}")
        };
        if fits(&joined) {
            line = joined;
            continue;
        }
        if !line.is_empty() {
            lines.push(std::mem::take(&mut line));
        }
        // The word alone: broken by characters when it does not fit.
        for c in word.chars() {
            let mut next = line.clone();
            next.push(c);
            if !line.is_empty() && !fits(&next) {
                lines.push(std::mem::take(&mut line));
                line.push(c);
            } else {
                line = next;
            }
        }
    }
    if !line.is_empty() || lines.is_empty() {
        lines.push(line);
    }
    lines
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn widths_scale_and_bold_is_wider() {
        let w = text_width("C-01, C-02", 15.0, false);
        assert!(w > 50.0 && w < 120.0, "{w}");
        assert!((text_width("C-01, C-02", 30.0, false) - 2.0 * w).abs() < 1e-9);
        assert!(text_width("converged", 15.0, true) > text_width("converged", 15.0, false));
    }

    #[test]
    fn wrapping_respects_the_width() {
        let text = "C-01, C-02, C-03, C-04, C-05, C-06, C-07, C-08";
        let lines = wrap_to_width(text, 100.0, 15.0, false);
        assert!(lines.len() > 1);
        assert!(lines.iter().all(|l| text_width(l, 15.0, false) <= 100.0));
        assert_eq!(lines.join(" "), text);
        // A word wider than the column is broken, not lost.
        let long = wrap_to_width("abcdefghijklmnopqrstuvwxyz", 60.0, 15.0, false);
        assert!(long.len() > 1);
        assert_eq!(long.concat(), "abcdefghijklmnopqrstuvwxyz");
    }
}
