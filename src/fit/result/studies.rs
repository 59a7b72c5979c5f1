//! The blocks the studies add to a fit result ([`crate::fit::studies`]): the whiteness test, the
//! model selection and the Monte Carlo σ's.

use crate::fit::result::FitStatus;
use serde::{Deserialize, Serialize};

/// The test of one channel.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ChannelWhiteness {
    /// Channel column name (`x_m`, `pitch_deg`, …).
    pub channel: String,
    /// Residuals in the sequence.
    pub n: usize,
    /// Lags in the statistic.
    pub lags: usize,
    /// Lag-1 autocorrelation of the weighted residuals.
    pub rho1: f64,
    /// Ljung–Box statistic.
    pub q: f64,
    /// P(Q_null ≥ q) under white measurement noise, from [`NULL_REPLICAS`] projected noise
    /// vectors (the p-value the test uses).
    pub p_value: f64,
    /// P(χ²(lags) ≥ q), the textbook asymptotic p-value (for comparison: it ignores the fit).
    #[serde(default)]
    pub p_value_asymptotic: f64,
    /// Whether the channel passes at the per-channel level.
    pub white: bool,
}

/// The whiteness block of a fit result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Whiteness {
    /// Test used, in words.
    pub test: String,
    /// Family-wise level over the channels.
    pub alpha: f64,
    /// Per-channel level (`alpha / channels tested`).
    pub alpha_channel: f64,
    /// Per channel.
    pub channels: Vec<ChannelWhiteness>,
    /// Whether every channel passes.
    pub white: bool,
    /// Lag truncation `L` of the corrected covariance (in stations).
    pub covariance_lags: usize,
}

/// The ranking criterion.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Criterion {
    /// Bayesian information criterion `χ² + n ln m`.
    Bic,
    /// Morelli's predicted squared error `χ²/m + 2 s²_max n/m`.
    Pse,
}

impl Criterion {
    /// Its name in files and on the command line (`bic`, `pse`).
    pub fn name(self) -> &'static str {
        match self {
            Criterion::Bic => "bic",
            Criterion::Pse => "pse",
        }
    }
}

/// How a model of the selection was reached.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(into = "String", try_from = "String")]
pub enum Step {
    /// The configuration's own terms.
    Start,
    /// Every candidate at once (for the comparison).
    Largest,
    /// One term (its key) added to the model it was reached from.
    Add(String),
    /// One term removed.
    Remove(String),
    /// The chosen polynomial terms of a coefficient (its key) replaced by the offered table.
    Table(String),
}

impl std::fmt::Display for Step {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Step::Start => f.write_str("start"),
            Step::Largest => f.write_str("largest"),
            Step::Add(k) => write!(f, "+{k}"),
            Step::Remove(k) => write!(f, "−{k}"),
            Step::Table(c) => write!(f, "{c} table"),
        }
    }
}

impl From<Step> for String {
    fn from(s: Step) -> String {
        s.to_string()
    }
}

impl TryFrom<String> for Step {
    type Error = String;
    fn try_from(s: String) -> Result<Step, String> {
        match s.as_str() {
            "start" => Ok(Step::Start),
            "largest" => Ok(Step::Largest),
            _ => {
                if let Some(k) = s.strip_prefix('+') {
                    Ok(Step::Add(k.to_string()))
                } else if let Some(k) = s.strip_prefix('−').or_else(|| s.strip_prefix('-')) {
                    Ok(Step::Remove(k.to_string()))
                } else if let Some(c) = s.strip_suffix(" table") {
                    Ok(Step::Table(c.to_string()))
                } else {
                    Err(format!(
                        "expected `start`, `largest`, `+key`, `−key` or `<coefficient> table`, found `{s}`"
                    ))
                }
            }
        }
    }
}

/// One model evaluated.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelRecord {
    /// Free terms of the model.
    pub terms: Vec<String>,
    /// χ² at the stated σ's (`None` when the model could not be simulated).
    pub chi2: Option<f64>,
    /// Free parameters (terms + state).
    pub n_free: usize,
    /// The criterion's value (`None` when the model's fit did not converge: never chosen).
    pub criterion_value: Option<f64>,
    /// Partial F of the term by which it differs from the model it was reached from.
    pub f: Option<f64>,
    /// How it was reached (in the file `start`, `+Cm.a3`, `−Cmqs.a4`, `largest`, `Cmqs table`).
    pub step: Step,
    /// Whether its fit converged (a model whose fit did not is never chosen).
    pub converged: bool,
}

/// The `selection` block of a fit result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Selection {
    /// The criterion the models were ranked by (`bic` or `pse` in the file).
    pub criterion: Criterion,
    /// Whether the hierarchy of powers was enforced.
    #[serde(default)]
    pub hierarchical: bool,
    /// Keys of the chosen model's free terms.
    pub chosen: Vec<String>,
    /// Candidates offered.
    pub candidates: Vec<String>,
    /// Every model fitted, in the order evaluated.
    pub models: Vec<ModelRecord>,
}

/// Read a number written as `null` (serde_json writes NaN so, e.g. the σ of fewer than two
/// converged refits) back as NaN.
fn nan_if_null<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Option::<f64>::deserialize(d).map(|v| v.unwrap_or(f64::NAN))
}

/// One term of the Monte Carlo block.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MonteCarloTerm {
    /// Term key (`Cm.a1`).
    pub key: String,
    /// Fitted value (the truth of the replicas).
    pub value: f64,
    /// Mean over the converged refits.
    #[serde(deserialize_with = "nan_if_null")]
    pub mean: f64,
    /// `mean − value`.
    #[serde(deserialize_with = "nan_if_null")]
    pub bias: f64,
    /// Standard deviation over the converged refits.
    #[serde(deserialize_with = "nan_if_null")]
    pub sigma_mc: f64,
    /// Robust standard deviation of the converged refits, `1.4826 × MAD` (the σ of a Gaussian;
    /// Huber & Ronchetti, *Robust Statistics*, 2nd ed., 2009, §5.1): beside `sigma_mc`, it tells a
    /// spread inflated by a few outlying refits (a heavy-tailed, non-linear term) from a uniformly
    /// wider one. Absent in files of older versions.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sigma_robust: Option<f64>,
    /// The fit's covariance σ (χ²_ν-scaled), for comparison.
    pub sigma: Option<f64>,
    /// Every converged refit's estimate, replica order (for the histogram).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub samples: Vec<f64>,
}

/// A replica whose refit did not converge (its estimates are left out of the statistics).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RefitFailure {
    /// Replica index (its noise stream).
    pub replica: usize,
    /// How the refit ended (`None`: it could not be set up, see `message`).
    pub status: Option<FitStatus>,
    /// The refit's message (or the set-up error).
    pub message: String,
    /// The start candidate the refit came from.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub start: String,
    /// The refit's reduced χ² (absent when it could not be set up).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reduced_chi2: Option<f64>,
}

/// The `monte_carlo` block of a fit result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MonteCarlo {
    /// Replicas.
    pub n: usize,
    /// Replicas whose refit converged.
    pub converged: usize,
    /// Seed.
    pub seed: u64,
    /// Noise standard deviation per channel (x_mm, y_mm, z_mm, pitch_deg, yaw_deg, roll_deg;
    /// null = not measured): the RMS over the channel's cells of the stated σ × √χ²_ν.
    pub noise: [Option<f64>; 6],
    /// Per free term.
    pub terms: Vec<MonteCarloTerm>,
    /// The refits that did not converge, replica order (absent in files of older versions).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub failures: Vec<RefitFailure>,
    /// Wall time of the run, s.
    pub elapsed_s: f64,
}
