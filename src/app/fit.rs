//! `fit`: one shot's fit job — the fit or the model selection, the residual whiteness test, the
//! Monte Carlo — composed once, and its result written without losing a converged one.

use crate::fit::build::at_solution::chosen_config;
use crate::fit::result::summary::residual_csv;
use crate::fit::studies::monte_carlo::{monte_carlo, MonteCarloSettings};
use crate::fit::studies::select::{select_and_fit, SelectSettings};
use crate::fit::studies::whiteness::test_fit;
use crate::fit::{fit_shot, FitConfig, FitError, FitResult};
use crate::input::Shot;
use crate::output::write_atomic;
use std::path::{Path, PathBuf};

/// How a shot is fitted.
#[derive(Debug, Clone, Copy)]
pub struct FitJob<'a> {
    /// The fit configuration.
    pub config: &'a FitConfig,
    /// Select the model structure first (`--select`).
    pub select: Option<&'a SelectSettings>,
    /// Test the residuals' whiteness at the chosen model (and give the coloured-noise σ).
    pub whiteness: bool,
    /// Refit replicas of the shot for Monte Carlo σ's (a converged fit only).
    pub monte_carlo: Option<MonteCarloSettings>,
}

/// Why a fit job stopped.
#[derive(Debug, thiserror::Error)]
pub enum JobError {
    /// The shot could not be fitted (bad input for the fit).
    #[error("cannot fit: {0}")]
    Fit(#[from] FitError),
    /// A setting out of its range.
    #[error(transparent)]
    Setting(#[from] crate::input::SettingError),
    /// The Monte Carlo's threads could not start.
    #[error("Monte Carlo: cannot start the worker threads: {0}")]
    Threads(#[from] rayon::ThreadPoolBuildError),
}

/// A fit job's result, with what its caller should tell the user.
#[derive(Debug, Clone)]
pub struct JobOutcome {
    /// The fit, with its whiteness and Monte Carlo blocks.
    pub fit: FitResult,
    /// What was skipped and why (a Monte Carlo of a fit that did not converge).
    pub notes: Vec<String>,
}

/// Run `job` on `shot`; `tick` is called after each Monte Carlo replica.
pub fn fit_job(
    shot: &Shot,
    job: &FitJob,
    tick: &(dyn Fn() + Sync),
) -> Result<JobOutcome, JobError> {
    if let Some(m) = &job.monte_carlo {
        m.validate()?;
    }
    let mut fit = match job.select {
        Some(s) => select_and_fit(shot, job.config, s)?,
        None => fit_shot(shot, job.config)?,
    };
    // The whiteness test at the chosen model's configuration (selection changes the terms).
    let used = if job.whiteness {
        test_fit(shot, job.config, &mut fit)
    } else {
        chosen_config(job.config, &fit)
    };
    let mut notes = vec![];
    if let Some(settings) = job.monte_carlo {
        if fit.status.is_success() {
            fit.monte_carlo = Some(monte_carlo(shot, &used, &fit, settings, tick)?);
        } else {
            notes.push(format!(
                "{}: Monte Carlo skipped: the fit did not converge",
                fit.shot
            ));
        }
    }
    Ok(JobOutcome { fit, notes })
}

/// Where a fit's JSON and residuals go: `<id>.fit.json`, `<id>.residuals.csv` — unless the fit
/// did not converge and the folder holds a converged result of the same shot, which is kept: the
/// new result is then `<id>.unconverged.fit.json` (and `.residuals.csv`) beside it, and the note
/// says so.
pub fn result_paths(out: &Path, fit: &FitResult) -> (PathBuf, PathBuf, Option<String>) {
    let json = out.join(format!("{}.fit.json", fit.shot));
    let csv = out.join(format!("{}.residuals.csv", fit.shot));
    if fit.status.is_success() {
        return (json, csv, None);
    }
    let kept = std::fs::read_to_string(&json)
        .ok()
        .and_then(|t| serde_json::from_str::<FitResult>(&t).ok())
        .filter(|old| old.status.is_success() && old.shot == fit.shot);
    if kept.is_none() {
        return (json, csv, None);
    }
    let alt = out.join(format!("{}.unconverged.fit.json", fit.shot));
    let note = format!(
        "{}: this fit did not converge ({}): the converged result in {} is kept, this one is written to {}",
        fit.shot,
        fit.status,
        json.display(),
        alt.display()
    );
    (
        alt,
        out.join(format!("{}.unconverged.residuals.csv", fit.shot)),
        Some(note),
    )
}

/// The files of a fit written into `out`.
#[derive(Debug, Clone)]
pub struct WrittenFit {
    /// `<id>.fit.json` (or `<id>.unconverged.fit.json` beside a kept converged result).
    pub json: PathBuf,
    /// Its residuals table.
    pub csv: PathBuf,
    /// Why the result went beside a kept one, when it did.
    pub kept_note: Option<String>,
}

impl WrittenFit {
    /// Whether a converged result of the shot was kept (this one written beside it).
    pub fn kept(&self) -> bool {
        self.kept_note.is_some()
    }
}

/// Write `fit`'s JSON and residuals into `out` ([`result_paths`]), each atomically; a file that
/// cannot be written is an [`super::OutputError`].
pub fn write_fit(fit: &FitResult, out: &Path) -> anyhow::Result<WrittenFit> {
    let (json, csv, kept_note) = result_paths(out, fit);
    write_atomic(&json, serde_json::to_string_pretty(fit)?.as_bytes())
        .map_err(|e| super::output_error(&json, &e))?;
    write_atomic(&csv, residual_csv(fit).as_bytes()).map_err(|e| super::output_error(&csv, &e))?;
    Ok(WrittenFit {
        json,
        csv,
        kept_note,
    })
}
