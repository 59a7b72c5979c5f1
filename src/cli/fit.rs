//! `rangefit fit SHOT.toml [--config FIT.toml] [--out DIR] [--reject-outliers] [--report]
//! [--select [--criterion bic|pse]] [--monte-carlo N [--seed S] [--jobs J]]`

use crate::app::fit::{fit_job, write_fit, FitJob, JobError};
use crate::fit::result::summary::summary_text;
use crate::fit::studies::monte_carlo::MonteCarloSettings;
use crate::fit::studies::select::{load_config, Criterion};
use crate::fit::FitConfig;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal as _;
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
    /// Select the model structure: forward stepwise over the config's `[select]` candidates,
    /// starting from its `[terms]`; the chosen model is the fit written.
    #[arg(long)]
    pub select: bool,
    /// Selection criterion (overrides `[select] criterion`).
    #[arg(long, value_enum)]
    pub criterion: Option<Criterion>,
    /// Monte Carlo σ: refit N replicas of the fitted shot with noise at the stated σ × √χ²_ν.
    #[arg(long, value_name = "N", allow_negative_numbers = true, value_parser = super::count)]
    pub monte_carlo: Option<usize>,
    /// Seed of the Monte Carlo noise.
    #[arg(long, default_value_t = 0, allow_negative_numbers = true, value_parser = super::whole_number)]
    pub seed: u64,
    /// Threads of the Monte Carlo refits (default: all cores); the result does not depend on it.
    #[arg(long, default_value_t = 0, allow_negative_numbers = true, value_parser = super::count)]
    pub jobs: usize,
}

/// A progress bar on stderr when it is a terminal (hidden otherwise).
fn progress(n: usize, prefix: &str) -> ProgressBar {
    let bar = if std::io::stderr().is_terminal() {
        ProgressBar::with_draw_target(Some(n as u64), ProgressDrawTarget::stderr())
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(
        ProgressStyle::with_template("{prefix:>7} [{bar:30}] {pos}/{len} ({elapsed}, ETA {eta})")
            .expect("a valid progress template")
            .progress_chars("=> "),
    );
    bar.set_prefix(prefix.to_string());
    bar
}

/// What a shot's fit says on the terminal: its summary (quiet: one status line and the flags as
/// warnings) and the files written.
fn print_fit(
    fit: &crate::fit::FitResult,
    quiet: bool,
    [json, csv]: [&PathBuf; 2],
    report: Option<&(crate::report::ReportFiles, Vec<PathBuf>)>,
) {
    if quiet {
        outln!(
            "{}: {}, χ²_ν = {:.3}",
            fit.shot,
            fit.status,
            fit.reduced_chi2
        );
        // Quiet is less to read, not less to know: the flags (a χ² beyond the noise band, an
        // unidentified term, …) still reach standard error.
        for fl in &fit.flags {
            errln!("warning: {}: [{}] {}", fit.shot, fl.kind, fl.message);
        }
        return;
    }
    outln!("{}", summary_text(fit));
    outln!("wrote {} and {}", json.display(), csv.display());
    if let Some((files, hist)) = report {
        outln!(
            "wrote {} ({} pages) and {} figures",
            files.pdf.display(),
            files.pdf_pages,
            files.figures.len()
        );
        for h in hist {
            outln!("wrote {}", h.display());
        }
    }
}

/// Fit each shot; exit 0 when all converged, 1 when some did not, 2 on bad input, 3 when the
/// output folder cannot be written (checked before any fitting).
pub fn run(args: FitArgs) -> anyhow::Result<ExitCode> {
    let (mut config, mut select) = match &args.config {
        Some(p) => load_config(p)?,
        None => (FitConfig::default(), None),
    };
    if args.select && select.is_none() {
        anyhow::bail!(
            "--select needs a fit configuration with a [select] table (--config FIT.toml with e.g. [select] candidates = {{ Cm = [\"a3\"] }})"
        );
    }
    if !args.select {
        select = None;
    }
    if let (Some(s), Some(c)) = (select.as_mut(), args.criterion) {
        s.criterion = c;
    }
    let mc = args.monte_carlo.map(|n| MonteCarloSettings {
        n,
        seed: args.seed,
        jobs: args.jobs,
    });
    if let Some(m) = mc {
        m.validate()
            .map_err(|e| anyhow::anyhow!("{}: {}", e.option(), e.message))?;
    }
    if args.reject_outliers {
        config.settings.reject_outliers = true;
    }
    crate::cli::check_writable(&args.out)?;
    let (mut bad_input, mut not_converged) = (0, 0);
    for path in &args.shots {
        let shot = match crate::input::load_shot(path) {
            Ok(s) => s,
            Err(e) => {
                errln!("invalid: {e}");
                bad_input += 1;
                continue;
            }
        };
        for w in &shot.warnings {
            errln!("warning: {w}");
        }
        let job = FitJob {
            config: &config,
            select: select.as_ref(),
            whiteness: true,
            monte_carlo: mc,
        };
        let bar = mc.map_or_else(ProgressBar::hidden, |m| progress(m.n, "refits"));
        let outcome = fit_job(&shot, &job, &|| bar.inc(1));
        bar.finish_and_clear();
        let fit = match outcome {
            Ok(o) => {
                for n in &o.notes {
                    errln!("{n}");
                }
                o.fit
            }
            Err(JobError::Fit(e)) => {
                errln!("cannot fit: {e}");
                bad_input += 1;
                continue;
            }
            Err(e) => return Err(e.into()),
        };
        // The files first, then the terminal: a reader who stops reading loses nothing.
        let written = write_fit(&fit, &args.out)?;
        if let Some(n) = &written.kept_note {
            errln!("{n}");
        }
        let (json, csv) = (&written.json, &written.csv);
        // A kept converged result keeps its report too.
        let kept = written.kept();
        if args.report && kept {
            errln!(
                "{}: no report written for it (the converged result's is kept)",
                fit.shot
            );
        }
        let report = if args.report && !kept {
            let files = crate::report::write_shot_report(&fit, &shot, &args.out)?;
            let hist = crate::report::monte_carlo::write_histograms(&fit, &args.out)
                .map_err(|e| anyhow::anyhow!("Monte Carlo histogram: {e}"))?;
            Some((files, hist))
        } else {
            None
        };
        if !fit.status.is_success() {
            not_converged += 1;
        }
        print_fit(&fit, args.quiet, [json, csv], report.as_ref());
    }
    Ok(if bad_input > 0 {
        ExitCode::from(2)
    } else if not_converged > 0 {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}
