//! PDF assembly: each page is an SVG (plotters' `SVGBackend` for figures, [`super::document`] and
//! [`super::table`] for text and tables), converted by svg2pdf into a form XObject with real,
//! selectable text in embedded DejaVu subsets, and placed on its own page by pdf-writer.
//!
//! Two traps of this route (measured on this stack: see docs/performance.md, "PDF") are closed here: text is resolved in
//! a font database holding only the embedded DejaVu faces, with every generic family mapped to
//! DejaVu Sans, so no text can vanish for want of a font; pages are checked to be opaque
//! ([`translucent_elements`]) by the tests, since each translucent element becomes a transparency
//! group.

use super::style;
use pdf_writer::{Content, Date, Finish, Name, Pdf, Rect, Ref, TextStr};
use std::collections::HashMap;
use std::sync::{Arc, OnceLock};
use svg2pdf::usvg;
use svg2pdf::usvg::fontdb;

/// A4 width, pt.
pub const A4_WIDTH_PT: f32 = 595.276;
/// A4 height, pt.
pub const A4_HEIGHT_PT: f32 = 841.89;

/// One page: an SVG and the page size it fills (its aspect should match).
#[derive(Debug, Clone, PartialEq)]
pub struct Page {
    /// The SVG document.
    pub svg: String,
    /// Page width, pt.
    pub width_pt: f32,
    /// Page height, pt.
    pub height_pt: f32,
}

impl Page {
    /// An A4 portrait page.
    pub fn a4(svg: String) -> Self {
        Page {
            svg,
            width_pt: A4_WIDTH_PT,
            height_pt: A4_HEIGHT_PT,
        }
    }
}

/// The document information dictionary.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct DocumentInfo {
    /// Title.
    pub title: String,
    /// Subject.
    pub subject: String,
    /// Creating tool and version.
    pub creator: String,
    /// Creation time (UTC): year, month, day, hour, minute, second.
    pub created_utc: Option<[u16; 6]>,
}

/// Why a PDF could not be assembled.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PdfError {
    /// A page's SVG did not parse.
    #[error("page {page}: the SVG does not parse: {message}")]
    Svg {
        /// 1-based page number.
        page: usize,
        /// The parser's message.
        message: String,
    },
    /// svg2pdf could not convert a page.
    #[error("page {page}: SVG to PDF conversion failed: {message}")]
    Convert {
        /// 1-based page number.
        page: usize,
        /// The converter's message.
        message: String,
    },
}

/// The font database of every page: the embedded DejaVu Sans faces, also standing in for the
/// generic families (sans-serif, serif, monospace…).
pub fn font_database() -> Arc<fontdb::Database> {
    static DB: OnceLock<Arc<fontdb::Database>> = OnceLock::new();
    DB.get_or_init(|| {
        let mut db = fontdb::Database::new();
        db.load_font_source(fontdb::Source::Binary(Arc::new(style::FONT_REGULAR)));
        db.load_font_source(fontdb::Source::Binary(Arc::new(style::FONT_BOLD)));
        db.set_sans_serif_family(style::FONT_FAMILY);
        db.set_serif_family(style::FONT_FAMILY);
        db.set_monospace_family(style::FONT_FAMILY);
        db.set_cursive_family(style::FONT_FAMILY);
        db.set_fantasy_family(style::FONT_FAMILY);
        Arc::new(db)
    })
    .clone()
}

/// Parse an SVG with the report fonts.
fn parse(svg: &str, page: usize) -> Result<usvg::Tree, PdfError> {
    let options = usvg::Options {
        font_family: style::FONT_FAMILY.to_string(),
        fontdb: font_database(),
        ..usvg::Options::default()
    };
    usvg::Tree::from_str(svg, &options).map_err(|e| PdfError::Svg {
        page,
        message: e.to_string(),
    })
}

/// Count the elements of an SVG drawn with an opacity below 1 (each would become a PDF
/// transparency group): `opacity`, `fill-opacity` or `stroke-opacity` attributes other than 1.
pub fn translucent_elements(svg: &str) -> usize {
    let mut n = 0;
    for attr in [" opacity=\"", " fill-opacity=\"", " stroke-opacity=\""] {
        let mut rest = svg;
        while let Some(i) = rest.find(attr) {
            rest = &rest[i + attr.len()..];
            let v = rest.split('"').next().unwrap_or("1");
            if v.trim().parse::<f64>().map_or(true, |o| o < 1.0) {
                n += 1;
            }
        }
    }
    n
}

/// Assemble pages into one PDF. Pages are converted independently (in parallel) and numbered into
/// one object space; the fonts of each page are subset and embedded by svg2pdf.
pub fn assemble(pages: &[Page], info: &DocumentInfo) -> Result<Vec<u8>, PdfError> {
    use rayon::prelude::*;
    let chunks: Vec<(pdf_writer::Chunk, Ref)> = pages
        .par_iter()
        .enumerate()
        .map(|(i, p)| {
            let tree = parse(&p.svg, i + 1)?;
            svg2pdf::to_chunk(&tree, svg2pdf::ConversionOptions::default()).map_err(|e| {
                PdfError::Convert {
                    page: i + 1,
                    message: e.to_string(),
                }
            })
        })
        .collect::<Result<_, _>>()?;

    let mut alloc = Ref::new(1);
    let catalog_id = alloc.bump();
    let tree_id = alloc.bump();
    let info_id = alloc.bump();
    let mut pdf = Pdf::new();
    let mut page_ids = Vec::with_capacity(pages.len());
    let svg_name = Name(b"P0");
    for (page, (chunk, svg_ref)) in pages.iter().zip(&chunks) {
        let mut map = HashMap::new();
        let chunk = chunk.renumber(|old| *map.entry(old).or_insert_with(|| alloc.bump()));
        let svg_id = map[svg_ref];
        let page_id = alloc.bump();
        let content_id = alloc.bump();
        page_ids.push(page_id);
        let (w, h) = (page.width_pt, page.height_pt);
        {
            let mut p = pdf.page(page_id);
            p.media_box(Rect::new(0.0, 0.0, w, h));
            p.parent(tree_id);
            p.contents(content_id);
            p.resources().x_objects().pair(svg_name, svg_id);
            p.finish();
        }
        let mut content = Content::new();
        content
            .save_state()
            .transform([w, 0.0, 0.0, h, 0.0, 0.0])
            .x_object(svg_name)
            .restore_state();
        pdf.stream(content_id, &content.finish());
        pdf.extend(&chunk);
    }
    pdf.catalog(catalog_id).pages(tree_id);
    pdf.pages(tree_id)
        .kids(page_ids.iter().copied())
        .count(page_ids.len() as i32);
    {
        let mut d = pdf.document_info(info_id);
        d.title(TextStr(&info.title));
        if !info.subject.is_empty() {
            d.subject(TextStr(&info.subject));
        }
        d.creator(TextStr(&info.creator));
        d.producer(TextStr(concat!(
            "rangefit ",
            env!("CARGO_PKG_VERSION"),
            " (svg2pdf, pdf-writer)"
        )));
        if let Some([y, mo, da, h, mi, s]) = info.created_utc {
            d.creation_date(
                Date::new(y)
                    .month(mo as u8)
                    .day(da as u8)
                    .hour(h as u8)
                    .minute(mi as u8)
                    .second(s as u8)
                    .utc_offset_hour(0)
                    .utc_offset_minute(0),
            );
        }
    }
    Ok(pdf.finish())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn translucency_is_counted() {
        assert_eq!(
            translucent_elements(r#"<rect opacity="1"/><path opacity="0.5"/>"#),
            1
        );
        assert_eq!(
            translucent_elements(r#"<rect fill-opacity="0.2" stroke-opacity="1"/>"#),
            1
        );
    }

    #[test]
    fn a_page_with_text_assembles() {
        let svg = r#"<svg xmlns="http://www.w3.org/2000/svg" width="100" height="141"><text x="10" y="20" font-family="sans-serif" font-size="10">Cma1 = -0.12</text></svg>"#;
        let pdf = assemble(
            &[Page::a4(svg.to_string())],
            &DocumentInfo {
                title: "t".into(),
                ..DocumentInfo::default()
            },
        )
        .unwrap();
        assert!(pdf.starts_with(b"%PDF-"));
        // A font was embedded: the text did not vanish.
        let s = String::from_utf8_lossy(&pdf);
        assert!(
            s.contains("/FontFile2") || s.contains("/FontFile3"),
            "no embedded font"
        );
    }
}
