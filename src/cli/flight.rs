//! `rangefit flight FLIGHT.toml --out DIR [--samples N] [--seed S] [--jobs J]`: fly the full-scale
//! vehicle through its entry with the range's aerodynamics; write `flight.json`, `flight.csv`, the
//! figures and `flight.pdf`.

use super::result_file::{load_result, Accept, ResultFile};
use crate::flight::file::{load_flight, AeroSpec};
use crate::flight::result::{FlightCase, FlightResult, MIN_SAMPLES};
use crate::flight::similitude::RangeShot;
use crate::flight::{fly_all, FlightAero, FlightSettings};
use crate::input::InputError;
use crate::output::write_atomic;
use anyhow::Context;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::path::{Path, PathBuf};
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
}

/// The aerodynamics a flight file names, with the range shots behind them.
fn resolve_aero(
    spec: &AeroSpec,
    vehicle: &crate::flight::Vehicle,
) -> anyhow::Result<(FlightAero, Vec<RangeShot>)> {
    match spec {
        AeroSpec::Source { path, uncertainty } => {
            let name = path.display().to_string();
            match load_result(path, Accept::FitOrGroup)? {
                ResultFile::Fit(f) => {
                    Ok((FlightAero::of_fit(name, &f), vec![RangeShot::of_fit(&f)]))
                }
                ResultFile::Group(g) => {
                    let a = FlightAero::of_group(name.clone(), &g, *uncertainty)
                        .ok_or_else(|| anyhow::anyhow!("{name}: a group result without members"))?;
                    Ok((a, g.members.iter().map(RangeShot::of_fit).collect()))
                }
            }
        }
        AeroSpec::Inline {
            model,
            mach_range,
            alpha_t_max_deg,
        } => Ok((
            FlightAero::inline(model.clone(), *mach_range, *alpha_t_max_deg, vehicle),
            vec![],
        )),
    }
}

/// Why a flight file cannot be flown as given.
#[derive(Debug, thiserror::Error)]
pub enum CaseError {
    /// The flight file itself (file, line or field named).
    #[error(transparent)]
    File(#[from] InputError),
    /// Its aerodynamics: the source cannot be read, or has no covariance for `--samples`.
    #[error("{}: field '{field}': {message}", path.display())]
    Aero {
        /// The flight file.
        path: PathBuf,
        /// `aero.source` or `aero`.
        field: &'static str,
        /// What is wrong.
        message: String,
    },
}

/// The flight a flight file describes, its aerodynamic source read (with the range shots behind
/// it); `samples > 0` needs the terms' covariance. Shared by `run` and the Python package.
pub fn load_case(path: &Path, samples: usize) -> Result<FlightCase, CaseError> {
    let spec = load_flight(path)?;
    let (aero, range_shots) =
        resolve_aero(&spec.aero, &spec.vehicle).map_err(|e| CaseError::Aero {
            path: path.to_path_buf(),
            field: "aero.source",
            message: format!("{e:#}"),
        })?;
    if samples > 0 && !aero.has_covariance() {
        return Err(CaseError::Aero {
            path: path.to_path_buf(),
            field: "aero",
            message: format!("--samples needs the terms' covariance, and {} has none (inline terms, or every term held): give a fit or group result as aero.source, or fly without --samples", aero.source),
        });
    }
    Ok(FlightCase {
        name: spec.name.clone(),
        vehicle: spec.vehicle,
        planet: spec.planet.clone(),
        entry: spec.entry,
        stop: spec.stop,
        aero,
        range_shots,
    })
}

/// The files of a flight, written into `out` (created): `flight.json`, `flight.csv`, the
/// figures and `flight.pdf`; returns them, the figures last.
pub fn write_outputs(result: &FlightResult, out: &Path) -> anyhow::Result<Vec<PathBuf>> {
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let json = out.join("flight.json");
    write_atomic(&json, serde_json::to_string_pretty(result)?.as_bytes())
        .with_context(|| format!("cannot write {}", json.display()))?;
    let csv = out.join("flight.csv");
    write_atomic(&csv, result.to_csv().as_bytes())
        .with_context(|| format!("cannot write {}", csv.display()))?;
    let figs = crate::report::flight::write_figures(result, out)
        .map_err(|e| anyhow::anyhow!("flight figure: {e}"))?;
    let pdf = out.join("flight.pdf");
    crate::report::flight::write_pdf(result, &pdf)
        .map_err(|e| anyhow::anyhow!("flight PDF: {e}"))?;
    let mut files = vec![json, csv, pdf];
    files.extend(figs);
    Ok(files)
}

/// Fly; exit 0 on success, 2 for a bad flight file or source.
pub fn run(args: FlightArgs) -> anyhow::Result<ExitCode> {
    if args.samples > 0 && args.samples < MIN_SAMPLES {
        anyhow::bail!("--samples: expected 0 or at least {MIN_SAMPLES} (the 5 and 95 % points need them), found {}", args.samples);
    }
    if args.jobs == Some(0) {
        anyhow::bail!("--jobs: expected a number ≥ 1, found 0");
    }
    let case = match load_case(&args.flight, args.samples) {
        Ok(c) => c,
        Err(e) => {
            errln!("invalid: {e}");
            return Ok(ExitCode::from(2));
        }
    };
    let settings = FlightSettings {
        samples: args.samples,
        seed: args.seed,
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
    let mut pool = rayon::ThreadPoolBuilder::new();
    if let Some(j) = args.jobs {
        pool = pool.num_threads(j);
    }
    let pool = pool.build().context("cannot start the worker threads")?;
    let result = pool.install(|| fly_all(&case, &settings, &|| bar.inc(1)));
    bar.finish_and_clear();
    let result = match result {
        Ok(r) => r,
        Err(e) => {
            errln!("failed: {}: {e}", args.flight.display());
            return Ok(ExitCode::from(1));
        }
    };
    outln!("{}: {}", result.name, result.statement());
    for w in &result.warnings {
        errln!("warning: {w}");
    }
    let files = write_outputs(&result, &args.out)?;
    super::print_written(&files);
    Ok(ExitCode::SUCCESS)
}
