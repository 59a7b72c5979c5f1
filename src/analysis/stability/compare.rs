//! An external effective-damping table (`--compare TABLE.csv`: forced oscillation, CFD) and its
//! comparison with a fit.
//!
//! The table is CSV with a header naming, in any order, `mach, amplitude_deg, cmqs, cmqs_sigma,
//! source`; `cmqs_sigma` may be empty (unknown) and `source` is free text. `cmqs` is the
//! *effective* damping at that amplitude (normalisation `qD/2V`), comparable with
//! `C_mqs,eff(A, M)` of the fit.

use super::result::{ComparisonRow, StabilitySource};
use super::EffectivePoint;
use std::path::{Path, PathBuf};

/// A bad comparison table; names the file, line and column.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}: {}{message}", path.display(), line.map(|l| format!("line {l}: ")).unwrap_or_default())]
pub struct CompareError {
    /// The file.
    pub path: PathBuf,
    /// 1-based line, when the fault is on one.
    pub line: Option<usize>,
    /// What is wrong.
    pub message: String,
}

/// One row of a comparison table.
#[derive(Debug, Clone, PartialEq)]
pub struct CompareRow {
    /// Mach number.
    pub mach: f64,
    /// Amplitude, deg.
    pub amplitude_deg: f64,
    /// Effective damping.
    pub cmqs: f64,
    /// Its 1σ, if given.
    pub cmqs_sigma: Option<f64>,
    /// Where it comes from.
    pub source: String,
    /// Line in the file.
    pub line: usize,
}

impl CompareRow {
    /// The row as a point for [`super::local_from_effective`].
    pub fn point(&self) -> EffectivePoint {
        EffectivePoint {
            mach: self.mach,
            amplitude_rad: self.amplitude_deg.to_radians(),
            cmqs_eff: self.cmqs,
            sigma: self.cmqs_sigma,
        }
    }
}

/// The required columns.
pub const COLUMNS: [&str; 5] = ["mach", "amplitude_deg", "cmqs", "cmqs_sigma", "source"];

/// Parse a comparison table's text; `path` names it in errors.
pub fn parse_table(text: &str, path: &Path) -> Result<Vec<CompareRow>, CompareError> {
    let err = |line: Option<usize>, message: String| CompareError {
        path: path.to_path_buf(),
        line,
        message,
    };
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(true)
        .trim(csv::Trim::All)
        .flexible(false)
        .from_reader(text.as_bytes());
    let header = rdr
        .headers()
        .map_err(|e| err(Some(1), format!("cannot read the header: {e}")))?
        .clone();
    let mut idx = [0usize; 5];
    for (k, name) in COLUMNS.iter().enumerate() {
        idx[k] = header.iter().position(|h| h == *name).ok_or_else(|| {
            err(
                Some(1),
                format!(
                    "missing column '{name}' (expected columns {})",
                    COLUMNS.join(", ")
                ),
            )
        })?;
    }
    let mut rows = vec![];
    for rec in rdr.records() {
        let rec = rec.map_err(|e| {
            let line = e.position().map(|p| p.line() as usize);
            err(line, format!("{e}"))
        })?;
        let line = rec.position().map_or(0, |p| p.line() as usize);
        let num = |k: usize, required: bool| -> Result<Option<f64>, CompareError> {
            let s = rec.get(idx[k]).unwrap_or("");
            if s.is_empty() {
                return if required {
                    Err(err(Some(line), format!("column '{}': empty", COLUMNS[k])))
                } else {
                    Ok(None)
                };
            }
            match s.parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(Some(v)),
                _ => Err(err(
                    Some(line),
                    format!("column '{}': expected a number, found \"{s}\"", COLUMNS[k]),
                )),
            }
        };
        let mach = num(0, true)?.unwrap_or(0.0);
        let amplitude_deg = num(1, true)?.unwrap_or(0.0);
        let cmqs = num(2, true)?.unwrap_or(0.0);
        let cmqs_sigma = num(3, false)?;
        if mach < 0.0 {
            return Err(err(
                Some(line),
                format!("column 'mach': must be ≥ 0, found {mach}"),
            ));
        }
        if !(amplitude_deg > 0.0 && amplitude_deg < 90.0) {
            return Err(err(
                Some(line),
                format!("column 'amplitude_deg': must be in (0, 90), found {amplitude_deg}"),
            ));
        }
        if let Some(s) = cmqs_sigma {
            if s < 0.0 {
                return Err(err(
                    Some(line),
                    format!("column 'cmqs_sigma': must be ≥ 0, found {s}"),
                ));
            }
        }
        rows.push(CompareRow {
            mach,
            amplitude_deg,
            cmqs,
            cmqs_sigma: cmqs_sigma.filter(|s| *s > 0.0),
            source: rec.get(idx[4]).unwrap_or("").to_string(),
            line,
        });
    }
    if rows.is_empty() {
        return Err(err(None, "no data rows".into()));
    }
    Ok(rows)
}

/// Read and parse a comparison table.
pub fn load_table(path: &Path) -> Result<Vec<CompareRow>, CompareError> {
    let text = std::fs::read_to_string(path).map_err(|e| CompareError {
        path: path.to_path_buf(),
        line: None,
        message: format!("cannot read: {e}"),
    })?;
    parse_table(&text, path)
}

/// Compare a table with a fit, each row at its own Mach number and amplitude. A row whose Mach
/// number the fit does not cover ([`StabilitySource::covers_mach`]) is listed with the fit's
/// extrapolated value but no z-score: a difference there measures the extrapolation, not the data.
pub fn compare(src: &StabilitySource, rows: &[CompareRow]) -> Vec<ComparisonRow> {
    rows.iter()
        .map(|r| {
            let e = src.model.cmqs_planar(r.amplitude_deg.to_radians(), r.mach);
            let s2 = e.sigma.unwrap_or(0.0).powi(2) + r.cmqs_sigma.unwrap_or(0.0).powi(2);
            let d = e.value - r.cmqs;
            let outside = !src.covers_mach(r.mach);
            ComparisonRow {
                mach: r.mach,
                amplitude_deg: r.amplitude_deg,
                source: r.source.clone(),
                cmqs_table: r.cmqs,
                cmqs_table_sigma: r.cmqs_sigma,
                cmqs_fit: e.value,
                cmqs_fit_sigma: e.sigma,
                difference: d,
                difference_sigma: (s2 > 0.0 && !outside).then(|| d / s2.sqrt()),
                extrapolated: src.extrapolated(r.amplitude_deg, r.mach),
                outside_mach_range: outside,
            }
        })
        .collect()
}
