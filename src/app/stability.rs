//! `stability`: read a fit or group result as the analysis's source (refusing one that did not
//! converge), run the analysis with its comparison table, and write its files.

use super::result_file::{check_converged, load_result, Accept, ResultFile};
use crate::analysis::stability::compare::{compare, load_table, CompareRow};
use crate::analysis::stability::result::StabilitySource;
use crate::analysis::stability::{analyse, AnalysisSettings, StabilityResult};
use crate::campaign::outputs::group_slug;
use crate::fit::result::group::Uncertainty;
use crate::report::file_stem;
use crate::report::stability::{write_stability, StabilityData, StabilityFiles};
use anyhow::{bail, Context};
use std::path::Path;

/// Read a fit or group result; a range or body value the analysis cannot use (a file edited by
/// hand) is an error naming the file and the field.
/// A result that did not converge is refused (its coefficients are not a result) unless
/// `allow_unconverged`, which the source's notes then record.
pub fn load_source(
    path: &Path,
    uncertainty: Uncertainty,
    allow_unconverged: bool,
) -> anyhow::Result<(StabilitySource, String)> {
    let (mut src, stem, member, status, message) = match load_result(path, Accept::FitOrGroup)? {
        ResultFile::Group(g) => {
            let src = StabilitySource::of_group(&g, uncertainty)
                .with_context(|| format!("{}: the group has no member shots", path.display()))?;
            (src, group_slug(&g.name), "members[0].", g.status, g.message)
        }
        ResultFile::Fit(f) => {
            let src = StabilitySource::of_fit(&f);
            (src, file_stem(&f.shot), "", f.status, f.message)
        }
    };
    let verbs = ["analyse", "analysed"];
    if let Some(note) = check_converged(
        &path.display().to_string(),
        status,
        &message,
        allow_unconverged,
        verbs,
    )? {
        src.notes.push(note);
    }
    check_source(&src, path, member)?;
    Ok((src, stem))
}

/// The source of a fit in memory (Python's result), refused as [`load_source`] refuses one.
pub fn source_of_fit(
    fit: &crate::fit::FitResult,
    allow_unconverged: bool,
) -> anyhow::Result<StabilitySource> {
    let name = format!("fit {}", fit.shot);
    let mut src = StabilitySource::of_fit(fit);
    let verbs = ["analyse", "analysed"];
    if let Some(note) = check_converged(&name, fit.status, &fit.message, allow_unconverged, verbs)?
    {
        src.notes.push(note);
    }
    check_source(&src, Path::new(&name), "")?;
    Ok(src)
}

/// The numbers the analysis spans or divides by: the Mach and α_t ranges finite and ordered, the
/// body's m, D, I_y and the air density finite and > 0. `member` prefixes the fields of the body
/// and the air (a group's are those of its first member).
fn check_source(src: &StabilitySource, path: &Path, member: &str) -> anyhow::Result<()> {
    for (name, [lo, hi]) in [
        ("mach_range", src.mach_range),
        ("alpha_t_range_deg", src.alpha_t_range_deg),
    ] {
        if !(lo.is_finite() && hi.is_finite() && 0.0 <= lo && lo <= hi) {
            bail!(
                "{}: field '{name}': expected [lowest, highest] with 0 ≤ lowest ≤ highest, found [{lo}, {hi}]",
                path.display()
            );
        }
    }
    let b = &src.model.body;
    for (name, v) in [
        ("mass_kg", b.mass_kg),
        ("diameter_m", b.diameter_m),
        ("iyy_kg_m2", b.iyy_kg_m2),
    ] {
        if !(v.is_finite() && v > 0.0) {
            bail!(
                "{}: field '{member}body.{name}': expected a number > 0, found {v}",
                path.display()
            );
        }
    }
    let rho = src.model.density_kg_m3;
    if !(rho.is_finite() && rho > 0.0) {
        bail!(
            "{}: field '{member}atmosphere': the air density it gives is {rho} kg/m³, expected a number > 0",
            path.display()
        );
    }
    Ok(())
}

/// The source about the trim asked for (`--about DEG`; `None`: the one the data hold).
pub fn about(src: StabilitySource, about_deg: Option<f64>) -> Result<StabilitySource, String> {
    match about_deg {
        Some(deg) => src.about_deg(deg),
        None => Ok(src),
    }
}

/// The analysis of `src` with `settings` (checked), compared with the table at `compare_path`.
pub fn run(
    src: &StabilitySource,
    settings: &AnalysisSettings,
    compare_path: Option<&Path>,
) -> anyhow::Result<(StabilityResult, Vec<CompareRow>)> {
    settings.validate()?;
    let table = match compare_path {
        Some(p) => load_table(p)?,
        None => vec![],
    };
    let mut result = analyse(src, settings);
    result.comparison = compare(src, &table);
    Ok((result, table))
}

/// The analysis's files (`<stem>.stability.json`, `.csv`, the figures) in `out`.
pub fn write(
    src: &StabilitySource,
    result: &StabilityResult,
    table: &[CompareRow],
    stem: &str,
    out: &Path,
) -> anyhow::Result<StabilityFiles> {
    write_stability(
        &StabilityData {
            source: src,
            result,
            compare: table,
        },
        stem,
        out,
    )
    .with_context(|| format!("{}: cannot write the stability files", src.name))
}
