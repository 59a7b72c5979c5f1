//! `report`: a fit result with its measured shot (found beside the result when it has moved),
//! refused when it did not converge unless asked, and the slender-body estimate to set beside it.

use super::result_file::{check_converged, load_fit};
use crate::analysis::slender::{ShotConditions, SlenderEstimate};
use crate::fit::FitResult;
use crate::input::load_shot;
use crate::input::Shot;
use anyhow::{bail, Context};
use std::path::{Path, PathBuf};

/// The shot file of a result: as recorded if it exists, else relative to the result's folder,
/// else its name alone beside the result. Returns the candidates tried when none exists.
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

/// The shot of `fit` (read from `fit_json`, or `None` for a result in memory): `shot` when given,
/// else the result's `shot_file` found by [`resolve_shot_file`]; it must be the result's shot.
pub fn shot_of(
    fit: &FitResult,
    fit_json: Option<&Path>,
    shot: Option<&Path>,
) -> anyhow::Result<Shot> {
    let from = fit_json.unwrap_or(Path::new(""));
    let path = match shot {
        Some(p) => p.to_path_buf(),
        None => resolve_shot_file(from, &fit.shot_file).map_err(|tried| {
            anyhow::anyhow!(
                "{}: shot file \"{}\" not found (tried {}); give it with --shot",
                fit_json.map_or_else(|| format!("fit {}", fit.shot), |p| p.display().to_string()),
                fit.shot_file,
                tried
                    .iter()
                    .map(|p| p.display().to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        })?,
    };
    let s = load_shot(&path)?;
    check_shot(&s, fit)?;
    Ok(s)
}

/// The shot must be the one the result fitted.
pub fn check_shot(shot: &Shot, fit: &FitResult) -> anyhow::Result<()> {
    if shot.id != fit.shot {
        bail!(
            "{}: shot id is \"{}\" but the fit result is for \"{}\"",
            shot.path.display(),
            shot.id,
            fit.shot
        );
    }
    Ok(())
}

/// The fit result at `path`, refused when it did not converge unless `allow_unconverged` (the
/// report's summary states the status either way).
pub fn load(path: &Path, allow_unconverged: bool) -> anyhow::Result<FitResult> {
    let fit = load_fit(path)?;
    check_converged(
        &path.display().to_string(),
        fit.status,
        &fit.message,
        allow_unconverged,
        ["report", "reported"],
    )?;
    Ok(fit)
}

/// The slender-body estimate at `path` (`rangefit estimate`'s `<name>.estimate.json`), its
/// validity checked against the fit's shot.
pub fn estimate_for(path: &Path, fit: &FitResult) -> anyhow::Result<SlenderEstimate> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut e: SlenderEstimate = serde_json::from_str(&text).with_context(|| {
        format!(
            "{}: not an estimate file of rangefit estimate",
            path.display()
        )
    })?;
    e.check_against(
        &ShotConditions::of_fit(fit, e.reference_diameter_m),
        &format!("fit {}", fit.shot),
    );
    Ok(e)
}
