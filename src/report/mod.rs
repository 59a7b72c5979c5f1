//! The shot report: PNG figures and a multi-page vector PDF from a fit and its measured shot.
//!
//! [`write_shot_report`] writes into an output folder:
//!
//! - `<shot>-<figure>.png` for each [`ShotFigure`];
//! - `<shot>-report.pdf`: title block, coefficient and initial-state tables, fit statistics and
//!   flags, every figure as a vector page, and the per-station residual table. Text is real text in
//!   embedded DejaVu subsets (selectable, searchable).
//!
//! Files are written atomically ([`crate::output::write_atomic`]).
//!
//! Layout: [`kit`] is the presentation kit shared with the campaign report (palette, formats,
//! axes, frame and legend, the [`kit::Figure`] trait, PNG and PDF output, text pages and tables);
//! the shot report on top of it is [`data`] (what is shown, computed once), [`figures`] (one
//! file per figure) and [`sections`] (one function per text section).

pub mod data;
pub mod figures;
pub mod flight;
pub mod kit;
pub mod monte_carlo;
pub mod plan;
pub mod sections;
pub mod stability;

pub use data::ReportData;
pub use figures::ShotFigure;
pub use kit::{pdf, style, DrawError, PixelStats, ReportError};

use crate::fit::FitResult;
use crate::input::Shot;
use kit::format::{date_string, utc_now};
use kit::{Document, Figure};
use std::path::{Path, PathBuf};

/// One written figure.
#[derive(Debug, Clone, PartialEq)]
pub struct FigureFile {
    /// The figure.
    pub figure: ShotFigure,
    /// The PNG.
    pub path: PathBuf,
    /// Its pixel statistics.
    pub stats: PixelStats,
}

/// What [`write_shot_report`] wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct ReportFiles {
    /// The PNG figures, in report order.
    pub figures: Vec<FigureFile>,
    /// The PDF.
    pub pdf: PathBuf,
    /// Number of PDF pages.
    pub pdf_pages: usize,
}

impl ReportFiles {
    /// The PNG paths.
    pub fn png_paths(&self) -> Vec<&Path> {
        self.figures.iter().map(|f| f.path.as_path()).collect()
    }
}

/// All PDF pages of a shot report (SVG), in order.
pub fn report_pages(d: &ReportData, made: [u16; 6]) -> Result<Vec<String>, ReportError> {
    let mut doc = Document::new(&format!("rangefit shot report \u{2014} {}", d.fit.shot));
    sections::front_pages(&mut doc, d, made);
    for (i, fig) in ShotFigure::ALL.iter().enumerate() {
        doc.push_page(kit::figure_page(fig, i + 1, d)?);
    }
    // The dynamic-stability section and its figures (issue 13).
    let next = stability::shot_stability_section(&mut doc, d, ShotFigure::ALL.len() + 1)?;
    // The Monte Carlo histograms of the damping terms, when the fit has a Monte Carlo block.
    for (i, h) in monte_carlo::histograms(d.fit).iter().enumerate() {
        doc.push_page(kit::figure_page(h, next + i, &())?);
    }
    sections::back_pages(&mut doc, d);
    Ok(doc.finish(&date_string(made)))
}

/// Write the PNG figures and the PDF of one shot into `out_dir` (created if missing).
pub fn write_shot_report(
    fit: &FitResult,
    shot: &Shot,
    out_dir: &Path,
) -> Result<ReportFiles, ReportError> {
    write_shot_report_with(fit, shot, out_dir, &ShotReportOptions::default())
}

/// What `rangefit report` adds to a shot report.
#[derive(Debug, Clone, Default)]
pub struct ShotReportOptions {
    /// A slender-body estimate of the body to set beside the fit on its own page section
    /// ([`crate::analysis::slender`]).
    pub estimate: Option<crate::analysis::slender::SlenderEstimate>,
    /// The stability pages' limit-cycle question range, deg (`--up-to`; `None`: the default).
    pub up_to_deg: Option<f64>,
}

/// [`write_shot_report`] with `options`: a slender-body estimate beside the fit, the stability
/// pages' question range.
pub fn write_shot_report_with(
    fit: &FitResult,
    shot: &Shot,
    out_dir: &Path,
    options: &ShotReportOptions,
) -> Result<ReportFiles, ReportError> {
    use rayon::prelude::*;
    kit::create_dir(out_dir)?;
    let mut d = ReportData::new(fit, shot)?;
    d.estimate = options.estimate.clone();
    d.up_to_deg = options.up_to_deg;
    let made = utc_now();
    let stem = file_stem(&fit.shot);
    // Figures (PNG) and the PDF are independent: render them side by side.
    let (figures, pdf) = rayon::join(
        || {
            ShotFigure::ALL
                .par_iter()
                .map(|&fig| {
                    let path = out_dir.join(format!("{stem}-{}.png", fig.slug()));
                    let stats = kit::write_png(&fig, &d, &path)?;
                    Ok(FigureFile {
                        figure: fig,
                        path,
                        stats,
                    })
                })
                .collect::<Result<Vec<_>, ReportError>>()
        },
        || -> Result<(PathBuf, usize), ReportError> {
            let info = pdf::DocumentInfo {
                title: format!("rangefit shot report: {}", fit.shot),
                subject: format!("6-DoF fit of shot {} ({})", fit.shot, fit.facility),
                creator: kit::creator(),
                created_utc: Some(made),
            };
            let path = out_dir.join(format!("{stem}-report.pdf"));
            let n = kit::write_pdf(&path, report_pages(&d, made)?, &info)?;
            Ok((path, n))
        },
    );
    let figures = figures?;
    let (pdf, pdf_pages) = pdf?;
    Ok(ReportFiles {
        figures,
        pdf,
        pdf_pages,
    })
}

/// A shot id made safe as a file-name stem (path separators and control characters replaced).
pub fn file_stem(id: &str) -> String {
    id.chars()
        .map(|c| {
            if c == '/' || c == '\\' || c == ':' || c.is_control() {
                '_'
            } else {
                c
            }
        })
        .collect()
}
