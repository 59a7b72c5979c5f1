//! One look for every figure and page: the palette, the fonts and the sizes.
//!
//! Colours are the Okabe–Ito palette (Okabe & Ito, *Color Universal Design*, 2008), safe for the
//! common colour-vision deficiencies, each with one role throughout: **blue = model/fit**,
//! **black/grey = measurement**, orange = amplitude envelope, vermillion = flagged outlier,
//! reddish purple = rejected outlier. Everything is opaque: a translucent stroke becomes one PDF
//! transparency group per element and bloats the PDF (measured on this stack: see docs/performance.md, "PDF").
//!
//! Text is DejaVu Sans, whose files are embedded ([`FONT_REGULAR`], [`FONT_BOLD`],
//! `assets/fonts/LICENSE`): the PDF takes its glyphs from the embedded data, and the PNGs are
//! rasterised by plotters' `ab_glyph` feature from the same bytes, registered once under the family
//! name and the generic families ([`register_fonts`]). No figure depends on fontconfig or on any
//! font installed on the machine.

use plotters::style::{Color as _, FontDesc, FontFamily, FontStyle, RGBColor, ShapeStyle};

/// DejaVu Sans Book (Bitstream Vera licence, `assets/fonts/LICENSE`).
pub const FONT_REGULAR: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");
/// DejaVu Sans Bold.
pub const FONT_BOLD: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans-Bold.ttf");
/// The font family name used in figures and pages.
pub const FONT_FAMILY: &str = "DejaVu Sans";

/// Fitted / model curves and their points.
pub const FIT: RGBColor = RGBColor(0, 114, 178);
/// The fitted curve's 1σ band: [`FIT`] mixed 22 % with white, opaque.
pub const FIT_BAND: RGBColor = RGBColor(201, 225, 239);
/// Measured points.
pub const MEASURED: RGBColor = RGBColor(20, 20, 20);
/// Measurement σ bars.
pub const SIGMA_BAR: RGBColor = RGBColor(110, 110, 110);
/// Measurement ±σ bands (residual plots).
pub const SIGMA_BAND: RGBColor = RGBColor(226, 226, 226);
/// The amplitude envelope (per-cycle peaks of α_t).
pub const ENVELOPE: RGBColor = RGBColor(230, 159, 0);
/// The trough envelope (per-cycle minima of α_t), and other secondary model curves.
pub const SECONDARY: RGBColor = RGBColor(0, 158, 115);
/// Flagged outliers (beyond the threshold, kept in the fit).
pub const FLAGGED: RGBColor = RGBColor(213, 94, 0);
/// Rejected outliers (left out of the fit).
pub const REJECTED: RGBColor = RGBColor(204, 121, 167);
/// Minor grid lines.
pub const GRID_LIGHT: RGBColor = RGBColor(240, 240, 240);
/// Major grid lines.
pub const GRID_BOLD: RGBColor = RGBColor(214, 214, 214);
/// Axes, text.
pub const INK: RGBColor = RGBColor(0, 0, 0);
/// Secondary text (captions, notes).
pub const MUTED: RGBColor = RGBColor(90, 90, 90);
/// Page and plot background.
pub const PAPER: RGBColor = RGBColor(255, 255, 255);

/// Figure title, px.
pub const TITLE_PX: f64 = 26.0;
/// Panel title, px.
pub const PANEL_TITLE_PX: f64 = 21.0;
/// Axis labels, px.
pub const LABEL_PX: f64 = 20.0;
/// Tick labels and legend text, px.
pub const TICK_PX: f64 = 17.0;
/// Small annotations (cell values of the heat map at most), px.
pub const NOTE_PX: f64 = 15.0;

/// Stroke width of fitted curves, px.
pub const CURVE_W: u32 = 2;
/// Radius of measured points, px.
pub const POINT_R: u32 = 4;

/// Register the embedded DejaVu faces with plotters, once per process: under [`FONT_FAMILY`] and
/// under the generic families plotters falls back to (`sans-serif`, `serif`, `monospace`), each in
/// the normal, bold, italic and oblique styles (italic and oblique drawn upright: only two faces are
/// embedded). Called by [`font`] and [`bold`], so every figure drawn through them has its fonts.
pub fn register_fonts() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        for family in [FONT_FAMILY, "sans-serif", "serif", "monospace"] {
            for (style, bytes) in [
                (FontStyle::Normal, FONT_REGULAR),
                (FontStyle::Italic, FONT_REGULAR),
                (FontStyle::Oblique, FONT_REGULAR),
                (FontStyle::Bold, FONT_BOLD),
            ] {
                // The bytes are the embedded DejaVu files, valid TrueType by construction: a
                // failure here is a broken build, which the report tests catch.
                if plotters::style::register_font(family, style, bytes).is_err() {
                    debug_assert!(false, "embedded font {family} did not parse");
                }
            }
        }
    });
}

/// The figure font at `px`.
pub fn font(px: f64) -> FontDesc<'static> {
    register_fonts();
    FontDesc::new(FontFamily::Name(FONT_FAMILY), px, FontStyle::Normal)
}

/// The bold figure font at `px`.
pub fn bold(px: f64) -> FontDesc<'static> {
    register_fonts();
    FontDesc::new(FontFamily::Name(FONT_FAMILY), px, FontStyle::Bold)
}

/// A solid stroke.
pub fn stroke(c: RGBColor, width: u32) -> ShapeStyle {
    ShapeStyle {
        color: c.to_rgba(),
        filled: false,
        stroke_width: width,
    }
}

/// A fill.
pub fn fill(c: RGBColor) -> ShapeStyle {
    ShapeStyle {
        color: c.to_rgba(),
        filled: true,
        stroke_width: 1,
    }
}

/// Diverging colour of a correlation `r ∈ [−1, 1]`: white at 0, [`FIT`] blue at −1, [`FLAGGED`]
/// vermillion at +1, linear in `|r|`.
pub fn diverging(r: f64) -> RGBColor {
    let r = if r.is_finite() {
        r.clamp(-1.0, 1.0)
    } else {
        0.0
    };
    let end = if r < 0.0 { FIT } else { FLAGGED };
    let t = r.abs();
    let mix = |a: u8| (255.0 + (f64::from(a) - 255.0) * t).round() as u8;
    RGBColor(mix(end.0), mix(end.1), mix(end.2))
}
