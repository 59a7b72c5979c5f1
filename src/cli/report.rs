//! `rangefit report FIT.json [--out DIR] [--shot SHOT.toml]`: write the PNG figures and the PDF
//! report of a fit result.
//!
//! The measured shot is re-loaded from the result's `shot_file`, which the fit records as the path
//! it was given (relative to the directory the fit ran in). It is looked up as given first (the
//! usual case: the report runs where the fit ran), then relative to the JSON's folder (results
//! moved together with their shots); `--shot` overrides both. The shot loaded must have the
//! result's shot id.

use crate::app::report::{estimate_for, load, shot_of};
use crate::report::write_shot_report_with;
use anyhow::Context;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `rangefit report`.
#[derive(Debug, clap::Args)]
pub struct ReportArgs {
    /// The fit result (`<id>.fit.json`).
    pub fit: PathBuf,
    /// Output folder (default: the folder of the fit result).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// The shot file (default: the result's `shot_file`, as given, else relative to the result).
    #[arg(long)]
    pub shot: Option<PathBuf>,
    /// A slender-body estimate (`rangefit estimate`'s `<name>.estimate.json`) to set beside the
    /// fitted terms, with its validity checked against the fit.
    #[arg(long)]
    pub estimate: Option<PathBuf>,
    /// The stability pages' limit-cycle question range (0, DEG] (as `rangefit stability --up-to`;
    /// default: the largest measured α_t × 1.5, at most 90).
    #[arg(long = "up-to", value_name = "DEG", allow_negative_numbers = true)]
    pub up_to: Option<f64>,
    /// Report a fit that did not converge (refused otherwise; the report's summary gives its
    /// status).
    #[arg(long)]
    pub allow_unconverged: bool,
}

/// Load the result and its shot, write the report, print what was written.
pub fn run(args: ReportArgs) -> anyhow::Result<ExitCode> {
    if let Some(u) = args.up_to {
        let question = crate::analysis::stability::AnalysisSettings {
            question: crate::analysis::stability::QuestionSettings {
                up_to_deg: Some(u),
                ..Default::default()
            },
            ..Default::default()
        };
        question
            .validate()
            .map_err(|e| anyhow::anyhow!("{}: {}", e.option(), e.message))?;
    }
    let fit = load(&args.fit, args.allow_unconverged)?;
    let shot = shot_of(&fit, Some(&args.fit), args.shot.as_deref())?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| crate::app::folder_of(&args.fit));
    crate::app::check_writable(&out)?;
    let t = std::time::Instant::now();
    let estimate = match &args.estimate {
        Some(p) => Some(estimate_for(p, &fit)?),
        None => None,
    };
    let options = crate::report::ShotReportOptions {
        estimate,
        up_to_deg: args.up_to,
    };
    let files = write_shot_report_with(&fit, &shot, &out, &options)
        .with_context(|| format!("shot {}: cannot write the report", fit.shot))?;
    for f in &files.figures {
        outln!("  wrote {}", f.path.display());
    }
    outln!(
        "  wrote {} ({} pages) in {:.2} s",
        files.pdf.display(),
        files.pdf_pages,
        t.elapsed().as_secs_f64()
    );
    Ok(ExitCode::SUCCESS)
}
