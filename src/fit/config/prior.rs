//! Priors: what is known of the coefficients before the shot (a CFD or forced-oscillation
//! database, a wind-tunnel table, a slender-body estimate), each a value with its 1σ on a term or
//! on a linear functional of the terms.
//!
//! ```toml
//! [priors]                          # a term
//! "Cm.a1" = { value = -0.118, sigma = 0.004 }
//! [[prior]]                         # a coefficient at a point (α_t, Mach; Mach defaults to M_ref)
//! coefficient = "Cmqs"
//! alpha_deg = 10.0                  # or amplitude_deg = 5.0: the planar effective damping (Cmqs only)
//! mach = 2.0
//! value = -0.12
//! sigma = 0.05
//! [[prior_table]]                   # every row of a table (CSV), path relative to this file
//! file = "cfd.csv"
//! coefficient = "Cmqs"
//! sigma = 0.05                      # or sigma_rel = 0.1, or a sigma column in the file
//! mach_range = [1.0, 1.5]           # optional: the rows to take
//! ```
//!
//! A prior table is CSV with a header: `mach` (optional: absent, every row is at `M_ref`), exactly
//! one of `alpha_deg` (the local coefficient at α_t) and `amplitude_deg` (the planar effective
//! damping at that amplitude, the form of the forced-oscillation tables and of `--compare`), the
//! value in a column named `value` or after the coefficient (`cmqs`, any case), optionally its σ in
//! `sigma` or `<value column>_sigma`, and a free-text `source`. Any other column is refused.
//!
//! Each prior adds the residual `(value − prediction)/σ` to the least-squares problem
//! ([`crate::fit::core::problem::PriorRow`]); the model is linear in its terms, so a prior is
//! exact in the same solver (Tarantola, *Inverse Problem Theory*, SIAM 2005, §3.2: a Gaussian
//! prior is a pseudo-observation of the parameters).

use super::TermKey;
use crate::physics::Coefficient;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// `[priors]`: a term's prior, `"Cm.a1" = { value = …, sigma = … }`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TermPriorFile {
    /// Prior value.
    pub value: f64,
    /// Its 1σ (> 0).
    pub sigma: f64,
}

/// `[[prior]]`: a coefficient's prior at one point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PointPriorFile {
    /// Coefficient key (`Cmqs`).
    pub coefficient: String,
    /// Total angle of attack of the local value, deg.
    #[serde(default)]
    pub alpha_deg: Option<f64>,
    /// Amplitude of the planar effective damping, deg (Cmqs only).
    #[serde(default)]
    pub amplitude_deg: Option<f64>,
    /// Mach number (default: the fit's reference Mach).
    #[serde(default)]
    pub mach: Option<f64>,
    /// Prior value.
    pub value: f64,
    /// Its 1σ (> 0).
    pub sigma: f64,
}

/// `[[prior_table]]`: every row of a table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PriorTableFile {
    /// The CSV file, relative to the configuration file.
    pub file: PathBuf,
    /// Coefficient key of its values.
    pub coefficient: String,
    /// 1σ of every row without its own.
    #[serde(default)]
    pub sigma: Option<f64>,
    /// Relative 1σ (× |value|) of every row without its own.
    #[serde(default)]
    pub sigma_rel: Option<f64>,
    /// Only the rows with `lo ≤ mach ≤ hi`.
    #[serde(default)]
    pub mach_range: Option<[f64; 2]>,
}

/// Where a prior bears.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PriorAt {
    /// A term's value.
    Term(TermKey),
    /// A coefficient's local value at `alpha_deg` and `mach` (None: the reference Mach).
    Point {
        /// Which coefficient.
        coefficient: Coefficient,
        /// Total angle of attack, deg.
        alpha_deg: f64,
        /// Mach number.
        mach: Option<f64>,
    },
    /// The planar effective damping `C_mqs,eff(A, M)` at amplitude `amplitude_deg`.
    Effective {
        /// Amplitude, deg.
        amplitude_deg: f64,
        /// Mach number (None: the reference Mach).
        mach: Option<f64>,
    },
}

/// A resolved prior.
#[derive(Debug, Clone, PartialEq)]
pub struct Prior {
    /// Where it bears.
    pub at: PriorAt,
    /// Prior value.
    pub value: f64,
    /// Its 1σ.
    pub sigma: f64,
    /// Where it was written (`[priors]`, `prior[2]`, `cfd.csv line 4`).
    pub source: String,
}

impl Prior {
    /// The prior's name: `Cm.a1`, `Cmqs(α_t 10°, M 2)`, `Cmqs,eff(A 5°, M 2)`.
    pub fn label(&self) -> String {
        let mach = |m: Option<f64>| m.map(|m| format!(", M {m}")).unwrap_or_default();
        match self.at {
            PriorAt::Term(k) => k.key(),
            PriorAt::Point {
                coefficient,
                alpha_deg,
                mach: m,
            } => format!("{coefficient}(α_t {alpha_deg}°{})", mach(m)),
            PriorAt::Effective {
                amplitude_deg,
                mach: m,
            } => format!("Cmqs,eff(A {amplitude_deg}°{})", mach(m)),
        }
    }

    /// The coefficient the prior bears on.
    pub fn coefficient(&self) -> Coefficient {
        match self.at {
            PriorAt::Term(k) => k.coefficient,
            PriorAt::Point { coefficient, .. } => coefficient,
            PriorAt::Effective { .. } => Coefficient::Cmqs,
        }
    }
}

/// Largest amplitude of an effective-damping prior, deg (the stability analysis's interval).
pub const MAX_AMPLITUDE_DEG: f64 = 90.0;

/// A prior's σ: finite and > 0.
fn check_sigma(field: &str, s: f64) -> Result<f64, String> {
    if s.is_finite() && s > 0.0 {
        Ok(s)
    } else {
        Err(format!(
            "{field}: sigma must be a finite number > 0, found {s}"
        ))
    }
}

fn coefficient_of(field: &str, s: &str) -> Result<Coefficient, String> {
    Coefficient::from_key(s).ok_or_else(|| {
        format!("{field}: unknown coefficient '{s}' (expected CA, CN, Cm, Cmqs, Clp, Cl0, Cnp)")
    })
}

/// Where a point (or table row) bears: exactly one of `alpha_deg`, `amplitude_deg`.
fn point_at(
    field: &str,
    coefficient: Coefficient,
    alpha_deg: Option<f64>,
    amplitude_deg: Option<f64>,
    mach: Option<f64>,
) -> Result<PriorAt, String> {
    if let Some(m) = mach {
        if !(m.is_finite() && m >= 0.0) {
            return Err(format!(
                "{field}: mach must be a finite number ≥ 0, found {m}"
            ));
        }
    }
    match (alpha_deg, amplitude_deg) {
        (Some(a), None) => {
            if !(a.is_finite() && (0.0..=180.0).contains(&a)) {
                return Err(format!("{field}: alpha_deg must be in [0, 180], found {a}"));
            }
            Ok(PriorAt::Point {
                coefficient,
                alpha_deg: a,
                mach,
            })
        }
        (None, Some(a)) => {
            if coefficient != Coefficient::Cmqs {
                return Err(format!(
                    "{field}: amplitude_deg is the effective pitch damping, a prior on Cmqs; {coefficient} takes alpha_deg"
                ));
            }
            if !(a.is_finite() && a > 0.0 && a < MAX_AMPLITUDE_DEG) {
                return Err(format!(
                    "{field}: amplitude_deg must be in (0, {MAX_AMPLITUDE_DEG}), found {a}"
                ));
            }
            Ok(PriorAt::Effective {
                amplitude_deg: a,
                mach,
            })
        }
        _ => Err(format!(
            "{field}: give exactly one of alpha_deg (the local value) and amplitude_deg (the effective damping)"
        )),
    }
}

/// The `[priors]` entry of `key`.
pub fn term_prior(key_text: &str, key: TermKey, f: &TermPriorFile) -> Result<Prior, String> {
    let field = format!("priors.\"{key_text}\"");
    if !f.value.is_finite() {
        return Err(format!("{field}: value must be finite"));
    }
    Ok(Prior {
        at: PriorAt::Term(key),
        value: f.value,
        sigma: check_sigma(&field, f.sigma)?,
        source: "[priors]".into(),
    })
}

/// The `[[prior]]` entry `i`.
pub fn point_prior(i: usize, f: &PointPriorFile) -> Result<Prior, String> {
    let field = format!("prior[{i}]");
    let c = coefficient_of(&format!("{field}.coefficient"), &f.coefficient)?;
    if !f.value.is_finite() {
        return Err(format!("{field}: value must be finite"));
    }
    Ok(Prior {
        at: point_at(&field, c, f.alpha_deg, f.amplitude_deg, f.mach)?,
        value: f.value,
        sigma: check_sigma(&field, f.sigma)?,
        source: field.clone(),
    })
}

/// The rows of `[[prior_table]]` entry `i`, its file relative to `dir`.
pub fn table_priors(i: usize, f: &PriorTableFile, dir: &Path) -> Result<Vec<Prior>, String> {
    let field = format!("prior_table[{i}]");
    let c = coefficient_of(&format!("{field}.coefficient"), &f.coefficient)?;
    let default_sigma = match (f.sigma, f.sigma_rel) {
        (Some(_), Some(_)) => {
            return Err(format!("{field}: give sigma or sigma_rel, not both"));
        }
        (Some(s), None) => Some(Sigma::Absolute(check_sigma(&field, s)?)),
        (None, Some(s)) => Some(Sigma::Relative(check_sigma(
            &format!("{field}.sigma_rel"),
            s,
        )?)),
        (None, None) => None,
    };
    if let Some([lo, hi]) = f.mach_range {
        if lo.is_nan() || hi.is_nan() || lo > hi {
            return Err(format!(
                "{field}.mach_range: need lower ≤ upper, found [{lo}, {hi}]"
            ));
        }
    }
    let path = dir.join(&f.file);
    let text = crate::input::error::read_text(&path).map_err(|e| format!("{field}.file: {e}"))?;
    let name = f.file.display().to_string();
    let rows = parse_prior_table(&text, &name, c).map_err(|e| format!("{field}.file: {e}"))?;
    let mut out = vec![];
    for row in rows {
        if let (Some([lo, hi]), Some(m)) = (f.mach_range, row.mach) {
            if m < lo || m > hi {
                continue;
            }
        }
        let at = format!("{name} line {}", row.line);
        let sigma = match (row.sigma, default_sigma) {
            (Some(s), _) => s,
            (None, Some(Sigma::Absolute(s))) => s,
            (None, Some(Sigma::Relative(r))) => r * row.value.abs(),
            (None, None) => {
                return Err(format!(
                    "{field}: {at}: no σ (give the file a sigma column, or the table sigma or sigma_rel)"
                ))
            }
        };
        out.push(Prior {
            at: point_at(&at, c, row.alpha_deg, row.amplitude_deg, row.mach)?,
            value: row.value,
            sigma: check_sigma(&format!("{field}: {at}"), sigma)?,
            source: at,
        });
    }
    if out.is_empty() {
        return Err(format!("{field}: no row of {name} within mach_range"));
    }
    Ok(out)
}

#[derive(Debug, Clone, Copy)]
enum Sigma {
    Absolute(f64),
    Relative(f64),
}

/// One row of a prior table.
#[derive(Debug, Clone, PartialEq)]
pub struct PriorTableRow {
    /// Mach number, if the table has the column.
    pub mach: Option<f64>,
    /// α_t of a local value, deg.
    pub alpha_deg: Option<f64>,
    /// Amplitude of an effective value, deg.
    pub amplitude_deg: Option<f64>,
    /// The value.
    pub value: f64,
    /// Its σ, when the row gives one (an empty cell: none).
    pub sigma: Option<f64>,
    /// 1-based line in the file.
    pub line: usize,
}

/// Parse a prior table (module page) of coefficient `c`; `name` names the file in errors, which
/// give the line and column.
pub fn parse_prior_table(
    text: &str,
    name: &str,
    c: Coefficient,
) -> Result<Vec<PriorTableRow>, String> {
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(true)
        .trim(csv::Trim::All)
        .flexible(false)
        .from_reader(text.as_bytes());
    let header = rdr
        .headers()
        .map_err(|e| format!("{name} line 1: cannot read the header: {e}"))?
        .clone();
    let value_names = ["value".to_string(), c.key().to_lowercase()];
    let mut col = PriorColumns::default();
    for (k, h) in header.iter().enumerate() {
        let lower = h.to_lowercase();
        let slot = match lower.as_str() {
            "mach" => &mut col.mach,
            "alpha_deg" => &mut col.alpha,
            "amplitude_deg" => &mut col.amplitude,
            "source" => &mut col.source,
            "sigma" => &mut col.sigma,
            s if value_names.iter().any(|v| v == s) => &mut col.value,
            s if value_names.iter().any(|v| s == format!("{v}_sigma")) => &mut col.sigma,
            _ => {
                return Err(format!(
                    "{name} line 1: unknown column '{h}' (a prior table of {c} has mach, alpha_deg or amplitude_deg, {} or value, optionally sigma or {}_sigma, and source)",
                    value_names[1], value_names[1]
                ))
            }
        };
        if slot.is_some() {
            return Err(format!("{name} line 1: column '{h}' repeats another"));
        }
        *slot = Some(k);
    }
    let Some(value_col) = col.value else {
        return Err(format!(
            "{name} line 1: no value column (name it '{}' or 'value')",
            value_names[1]
        ));
    };
    if col.alpha.is_some() == col.amplitude.is_some() {
        return Err(format!(
            "{name} line 1: give exactly one of the columns alpha_deg (local values) and amplitude_deg (effective damping)"
        ));
    }
    let mut rows = vec![];
    for rec in rdr.records() {
        let rec = rec.map_err(|e| {
            let line = e.position().map_or(0, |p| p.line());
            format!("{name} line {line}: {e}")
        })?;
        let line = rec.position().map_or(0, |p| p.line() as usize);
        let cell = |k: Option<usize>, required: bool| -> Result<Option<f64>, String> {
            let Some(k) = k else { return Ok(None) };
            let s = rec.get(k).unwrap_or("");
            if s.is_empty() {
                return if required {
                    Err(format!(
                        "{name} line {line}: column '{}': empty",
                        &header[k]
                    ))
                } else {
                    Ok(None)
                };
            }
            match s.parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(Some(v)),
                _ => Err(format!(
                    "{name} line {line}: column '{}': expected a number, found \"{s}\"",
                    &header[k]
                )),
            }
        };
        rows.push(PriorTableRow {
            mach: cell(col.mach, true)?,
            alpha_deg: cell(col.alpha, true)?,
            amplitude_deg: cell(col.amplitude, true)?,
            value: cell(Some(value_col), true)?.unwrap_or(0.0),
            sigma: cell(col.sigma, false)?,
            line,
        });
    }
    if rows.is_empty() {
        return Err(format!("{name}: no data rows"));
    }
    Ok(rows)
}

#[derive(Debug, Default)]
struct PriorColumns {
    mach: Option<usize>,
    alpha: Option<usize>,
    amplitude: Option<usize>,
    value: Option<usize>,
    sigma: Option<usize>,
    source: Option<usize>,
}
