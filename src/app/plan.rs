//! `plan`: write a plan's products (the prediction itself is [`crate::plan::evaluate`]).

use crate::output::write_atomic;
use crate::plan::PlanResult;
use anyhow::Context;
use std::path::{Path, PathBuf};

/// The files of a plan, written into `out` (created): `plan.json`, `plan.csv`, `plan.pdf` and
/// the figures; returns them, the figures last.
pub fn write_outputs(result: &PlanResult, out: &Path) -> anyhow::Result<Vec<PathBuf>> {
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let json = out.join("plan.json");
    write_atomic(&json, serde_json::to_string_pretty(result)?.as_bytes())
        .with_context(|| format!("cannot write {}", json.display()))?;
    let csv = out.join("plan.csv");
    write_atomic(&csv, crate::plan::plan_csv(result).as_bytes())
        .with_context(|| format!("cannot write {}", csv.display()))?;
    let figs = crate::report::plan::write_figures(result, out)
        .map_err(|e| anyhow::anyhow!("plan figure: {e}"))?;
    let pdf = out.join("plan.pdf");
    crate::report::plan::write_pdf(result, &pdf).map_err(|e| anyhow::anyhow!("plan PDF: {e}"))?;
    let mut files = vec![json, csv, pdf];
    files.extend(figs);
    Ok(files)
}
