//! `rangefit flight FLIGHT.toml --out DIR [--samples N] [--seed S] [--jobs J]`: fly the full-scale
//! vehicle through its entry with the range's aerodynamics; write `flight.json`, `flight.csv`, the
//! figures and `flight.pdf`.

use crate::app::flight::{fly, load_case, write_outputs};
use crate::flight::FlightSettings;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `rangefit flight`.
#[derive(Debug, clap::Args)]
pub struct FlightArgs {
    /// The flight file.
    pub flight: PathBuf,
    /// Output folder.
    #[arg(long, default_value = ".")]
    pub out: PathBuf,
    /// Re-fly with the aerodynamic terms drawn from their covariance this many times (at least 100).
    #[arg(long, default_value_t = 0)]
    pub samples: usize,
    /// Seed of the draws.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Worker threads of the sampled flights (default: all cores).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Fly the aerodynamics of a fit or group result that did not converge (refused otherwise);
    /// the result's warnings record it.
    #[arg(long)]
    pub allow_unconverged: bool,
}

/// Fly; exit 0 on success, 2 for a bad flight file or source.
pub fn run(args: FlightArgs) -> anyhow::Result<ExitCode> {
    let settings = FlightSettings {
        samples: args.samples,
        seed: args.seed,
    };
    settings
        .validate()
        .map_err(|e| anyhow::anyhow!("{}: {}", e.option(), e.message))?;
    if args.jobs == Some(0) {
        anyhow::bail!("--jobs: expected a number ≥ 1, found 0");
    }
    crate::app::check_writable(&args.out)?;
    let case = match load_case(&args.flight, args.samples, args.allow_unconverged) {
        Ok(c) => c,
        Err(e) => {
            errln!("invalid: {e}");
            return Ok(ExitCode::from(2));
        }
    };
    let bar = if args.samples > 0 && std::io::IsTerminal::is_terminal(&std::io::stderr()) {
        let b =
            ProgressBar::with_draw_target(Some(args.samples as u64), ProgressDrawTarget::stderr());
        b.set_style(
            ProgressStyle::with_template("sampled flights {bar:40} {pos}/{len} ({elapsed})")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        b
    } else {
        ProgressBar::hidden()
    };
    let result = fly(&case, &settings, args.jobs, &|| bar.inc(1))?;
    bar.finish_and_clear();
    let result = match result {
        Ok(r) => r,
        Err(e) => {
            errln!("failed: {}: {e}", args.flight.display());
            return Ok(ExitCode::from(1));
        }
    };
    let files = write_outputs(&result, &args.out)?;
    outln!("{}: {}", result.name, result.statement());
    for w in &result.warnings {
        errln!("warning: {w}");
    }
    super::print_written(&files);
    Ok(ExitCode::SUCCESS)
}
