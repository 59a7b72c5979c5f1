//! `rangefit fit SHOT.toml [--config FIT.toml] [--out DIR] [--reject-outliers] [--report]`

use crate::fit::summary::{residual_csv, summary_text};
use crate::fit::{fit_shot, FitConfig};
use crate::output::write_atomic;
use anyhow::Context;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `rangefit fit`.
#[derive(Debug, clap::Args)]
pub struct FitArgs {
    /// Shot file(s) to fit.
    #[arg(required = true)]
    pub shots: Vec<PathBuf>,
    /// Fit configuration (free/held terms, bounds, constraints, settings); default: the linear
    /// model CA.a0, CN.a1, Cm.a1, Cmqs.a0.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Output folder for `<id>.fit.json`, `<id>.residuals.csv` (and the report).
    #[arg(long, default_value = ".")]
    pub out: PathBuf,
    /// Refit without measurements beyond the outlier threshold (settings.outlier_sigma, 4σ).
    #[arg(long)]
    pub reject_outliers: bool,
    /// Also write the report (PNG figures + PDF).
    #[arg(long)]
    pub report: bool,
    /// Print only the status line per shot.
    #[arg(long, short)]
    pub quiet: bool,
}

/// Fit each shot; exit 0 when all converged, 1 when some did not, 2 on bad input.
pub fn run(args: FitArgs) -> anyhow::Result<ExitCode> {
    let mut config = match &args.config {
        Some(p) => FitConfig::load(p)?,
        None => FitConfig::default(),
    };
    if args.reject_outliers {
        config.settings.reject_outliers = true;
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let (mut bad_input, mut not_converged) = (0, 0);
    for path in &args.shots {
        let shot = match crate::input::load_shot(path) {
            Ok(s) => s,
            Err(e) => {
                eprintln!("invalid: {e}");
                bad_input += 1;
                continue;
            }
        };
        for w in &shot.warnings {
            eprintln!("warning: {w}");
        }
        let fit = match fit_shot(&shot, &config) {
            Ok(f) => f,
            Err(e) => {
                eprintln!("cannot fit: {e}");
                bad_input += 1;
                continue;
            }
        };
        if args.quiet {
            println!(
                "{}: {:?}, χ²_ν = {:.3}",
                fit.shot, fit.status, fit.reduced_chi2
            );
        } else {
            println!("{}", summary_text(&fit));
        }
        if !fit.status.is_success() {
            not_converged += 1;
        }
        let json = args.out.join(format!("{}.fit.json", fit.shot));
        write_atomic(&json, serde_json::to_string_pretty(&fit)?.as_bytes())
            .with_context(|| format!("cannot write {}", json.display()))?;
        let csv = args.out.join(format!("{}.residuals.csv", fit.shot));
        write_atomic(&csv, residual_csv(&fit).as_bytes())
            .with_context(|| format!("cannot write {}", csv.display()))?;
        println!("wrote {} and {}", json.display(), csv.display());
        if args.report {
            let files = crate::report::write_shot_report(&fit, &shot, &args.out)?;
            println!(
                "wrote {} ({} pages) and {} figures",
                files.pdf.display(),
                files.pdf_pages,
                files.figures.len()
            );
        }
    }
    Ok(if bad_input > 0 {
        ExitCode::from(2)
    } else if not_converged > 0 {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}
