//! The campaign report: PNG figures and a PDF, a content module over the presentation kit
//! ([`crate::report::kit`]: palette, fonts, frame, axes, figure pages, text pages and tables, PDF
//! assembly), shared with the shot report.
//!
//! [`write_campaign_report`] writes into the output folder:
//!
//! - `campaign-coefficients.png`: every aerodynamic term against Mach number — for each
//!   coefficient and α_t power `a`, the fit's `Σ_b c_(a,b) (M̄ − M_ref)^b` at its mean Mach `M̄`
//!   with the delta-method 1σ; single-shot fits as blue circles, group fits as black squares at the
//!   group's mean Mach with a horizontal bar for the group's Mach span (hollow: an explicit group;
//!   filled: a Mach-bin group);
//! - `campaign-amplitude.png`: the amplitude-growth figure — α_t against Mach for every shot on one
//!   plot (measured attitude with the fitted velocity as points, the fitted flight as curves), and
//!   the amplitude envelope (per-cycle peaks of the fitted α_t) against Mach, as in the published
//!   ballistic-range figures of the Mars Science Laboratory capsule (Schoenenberger, Yates & Hathaway,
//!   "Dynamic stability testing of the Mars Science Laboratory entry capsule", AIAA 2009-3917);
//! - `campaign-report.pdf`: a summary of the shots and groups, the group terms against the best
//!   single-shot σ, both figures as vector pages, and the aerodynamic database as tables
//!   ([`super::database`]).
//!
//! Layout: [`data`] (what is shown, computed once), [`figures`] (one file per figure),
//! [`sections`] (one function per text section).

pub mod data;
pub mod figures;
pub mod sections;

pub use data::CampaignData;
pub use figures::{CampaignFigure, PAGE_FIGURE_W};

use super::database::AeroDatabase;
use super::run::CampaignRun;
use crate::report::kit::format::{date_string, utc_now};
use crate::report::kit::{self, pdf, Document, Figure, ReportError};
use std::path::{Path, PathBuf};

/// All PDF pages of the campaign report (SVG), in order.
pub fn report_pages(d: &CampaignData, made: [u16; 6]) -> Result<Vec<String>, ReportError> {
    let mut doc = Document::new(&format!(
        "rangefit campaign report \u{2014} {}",
        d.run.campaign.name
    ));
    sections::front_pages(&mut doc, d, made);
    let figures = CampaignFigure::present(d);
    for (i, fig) in figures.iter().enumerate() {
        doc.push_page(kit::figure_page(fig, i + 1, d)?);
    }
    let g = &d.run.campaign.database;
    sections::database_pages(
        &mut doc,
        d.database,
        (g.mach_step, g.alpha_t_step_deg),
        d.run.campaign.uncertainty,
    );
    // A dynamic-stability section per converged group fit (explicit and Mach-bin groups).
    crate::report::stability::campaign_stability_sections(
        &mut doc,
        &d.stability,
        figures.len() + 1,
    )?;
    Ok(doc.finish(&date_string(made)))
}

/// Write the campaign figures (PNG) and `campaign-report.pdf` into `out` (created if missing);
/// returns the files written. The figures and the PDF are rendered side by side (and the PDF's
/// pages in parallel) on the current rayon pool; the bytes do not depend on its size.
pub fn write_campaign_report(
    run: &CampaignRun,
    db: &AeroDatabase,
    out: &Path,
) -> Result<Vec<PathBuf>, ReportError> {
    use rayon::prelude::*;
    kit::create_dir(out)?;
    let d = CampaignData::new(run, db);
    let made = utc_now();
    let (figures, pdf) = rayon::join(
        || {
            CampaignFigure::present(&d)
                .par_iter()
                .map(|fig| {
                    let path = out.join(format!("campaign-{}.png", fig.slug()));
                    kit::write_png(fig, &d, &path)?;
                    Ok(path)
                })
                .collect::<Result<Vec<_>, ReportError>>()
        },
        || -> Result<PathBuf, ReportError> {
            let info = pdf::DocumentInfo {
                title: format!("rangefit campaign report: {}", run.campaign.name),
                subject: format!("{} shots, {} group fits", run.shots.len(), run.groups.len()),
                creator: kit::creator(),
                created_utc: Some(made),
            };
            let path = out.join("campaign-report.pdf");
            kit::write_pdf(&path, report_pages(&d, made)?, &info)?;
            Ok(path)
        },
    );
    let mut written = figures?;
    written.push(pdf?);
    Ok(written)
}
