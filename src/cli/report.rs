//! `rangefit report FIT.json [--out DIR] [--shot SHOT.toml]`: write the PNG figures and the PDF
//! report of a fit result.
//!
//! The measured shot is re-loaded from the result's `shot_file`, which the fit records as the path
//! it was given (relative to the directory the fit ran in). It is looked up as given first (the
//! usual case: the report runs where the fit ran), then relative to the JSON's folder (results
//! moved together with their shots); `--shot` overrides both. The shot loaded must have the
//! result's shot id.

use super::result_file::load_fit;
use crate::input::load_shot;
use crate::report::write_shot_report_with;
use anyhow::{bail, Context};
use std::path::{Path, PathBuf};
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
}

/// The shot file of a result: as recorded if it exists, else relative to the result's folder.
/// Returns the candidates tried when neither exists.
pub fn resolve_shot_file(fit_json: &Path, shot_file: &str) -> Result<PathBuf, Vec<PathBuf>> {
    let as_given = PathBuf::from(shot_file);
    let mut tried = vec![as_given.clone()];
    if as_given.is_file() {
        return Ok(as_given);
    }
    if as_given.is_relative() {
        let dir = fit_json.parent().unwrap_or(Path::new(""));
        let beside = dir.join(&as_given);
        if beside.is_file() {
            return Ok(beside);
        }
        // Also the file name alone beside the result (results copied next to their shots).
        tried.push(beside);
        if let Some(name) = as_given.file_name() {
            let by_name = dir.join(name);
            if by_name.is_file() {
                return Ok(by_name);
            }
            tried.push(by_name);
        }
    }
    tried.dedup();
    Err(tried)
}

/// Load the result and its shot, write the report, print what was written.
pub fn run(args: ReportArgs) -> anyhow::Result<ExitCode> {
    let fit = load_fit(&args.fit)?;
    let shot_path = match &args.shot {
        Some(p) => p.clone(),
        None => resolve_shot_file(&args.fit, &fit.shot_file).map_err(|tried| {
            anyhow::anyhow!(
                "{}: shot file \"{}\" not found (tried {}); give it with --shot",
                args.fit.display(),
                fit.shot_file,
                tried
                    .iter()
                    .map(|p| p.display().to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        })?,
    };
    let shot = load_shot(&shot_path)?;
    if shot.id != fit.shot {
        bail!(
            "{}: shot id is \"{}\" but the fit result {} is for \"{}\"",
            shot_path.display(),
            shot.id,
            args.fit.display(),
            fit.shot
        );
    }
    let out = args.out.clone().unwrap_or_else(|| {
        args.fit
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .map_or_else(|| PathBuf::from("."), Path::to_path_buf)
    });
    let t = std::time::Instant::now();
    let estimate = match &args.estimate {
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .with_context(|| format!("cannot read {}", p.display()))?;
            let mut e: crate::analysis::slender::SlenderEstimate = serde_json::from_str(&text)
                .with_context(|| {
                    format!("{}: not an estimate file of rangefit estimate", p.display())
                })?;
            e.check_against(
                &crate::cli::estimate::conditions(&fit, e.reference_diameter_m),
                &format!("fit {}", fit.shot),
            );
            Some(e)
        }
        None => None,
    };
    let files = write_shot_report_with(&fit, &shot, &out, estimate.as_ref())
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
