//! `plan`: write a plan's products (the prediction itself is [`crate::plan::evaluate`]).

use crate::plan::PlanResult;
use std::path::{Path, PathBuf};

/// The files of a plan, written into `out` (created): `plan.json`, `plan.csv`, `plan.pdf` and
/// the figures; returns them, the figures last.
pub fn write_outputs(result: &PlanResult, out: &Path) -> anyhow::Result<Vec<PathBuf>> {
    let data = [
        (
            "plan.json",
            serde_json::to_string_pretty(result)?.into_bytes(),
        ),
        ("plan.csv", crate::plan::plan_csv(result).into_bytes()),
    ];
    super::write_products(
        out,
        "plan",
        &data,
        |dir| crate::report::plan::write_figures(result, dir),
        "plan.pdf",
        |pdf| crate::report::plan::write_pdf(result, pdf),
    )
}
