//! The result of a multiple fit, as written to `<name>.group.json`.

use crate::fit::result::{CoefficientEstimate, Correlation, FitResult, FitStatus, Flag};
use serde::{Deserialize, Serialize};
use std::borrow::Cow;

/// The result of a multiple fit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GroupFitResult {
    /// Tool name and version.
    pub tool: String,
    /// Group name.
    pub name: String,
    /// Shot ids of the group.
    pub shots: Vec<String>,
    /// How the fit ended.
    pub status: FitStatus,
    /// Status in words.
    pub message: String,
    /// Solver iterations.
    pub iterations: usize,
    /// Reference Mach number.
    pub mach_ref: f64,
    /// χ² over all shots.
    pub chi2: f64,
    /// Residual count.
    pub n_residuals: usize,
    /// Free parameters (shared terms + every shot's state).
    pub n_free: usize,
    /// Degrees of freedom.
    pub dof: usize,
    /// χ²/dof.
    pub reduced_chi2: f64,
    /// The shared aerodynamic terms.
    pub coefficients: Vec<CoefficientEstimate>,
    /// Correlation of the shared terms.
    pub correlation: Correlation,
    /// Group-level diagnostics.
    pub flags: Vec<Flag>,
    /// Mach range over all stations.
    pub mach_range: [f64; 2],
    /// α_t range over all stations, deg.
    pub alpha_t_range_deg: [f64; 2],
    /// Reynolds range over all stations.
    pub reynolds_range: [f64; 2],
    /// Per shot: its state, residuals and ranges under the shared terms.
    pub members: Vec<FitResult>,
    /// How well the members' single fits agreed on the shared terms before the group was fitted
    /// (absent when a member's fit gave no covariance of them).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub consistency: Option<Consistency>,
    /// The shot-to-shot scatter of the shared terms, a variance component of each (absent when
    /// fewer than two members' single fits give a covariance of the shared terms; absent too in
    /// results written before it existed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub repeatability: Option<Repeatability>,
    /// The priors on the shared terms and what the multiple fit made of them (as a single fit's
    /// `priors`); absent without priors.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub priors: Vec<crate::fit::result::prior::PriorEstimate>,
    /// The prior–data conflict test of the multiple fit; absent without priors.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub prior_test: Option<crate::fit::result::prior::PriorTest>,
    /// Wall time, s.
    pub elapsed_s: f64,
}

impl GroupFitResult {
    /// The estimate of a shared term by config key (`Cmqs.a2`).
    pub fn term_estimate(&self, key: &str) -> Option<&CoefficientEstimate> {
        self.coefficients.iter().find(|c| c.key == key)
    }

    /// The shared terms as a downstream product takes them. [`Uncertainty::Statistical`]: the joint
    /// fit's values, σ's and correlation, as written. [`Uncertainty::Total`]: each term the
    /// [`Repeatability`] block covers gets its random-effects value and total σ (its 95 % interval
    /// ±1.96 σ_total), and the correlation is the total one; without that block (fewer than two
    /// members with a covariance) the statistical terms, and `used` says so.
    pub fn shared_terms(&self, asked: Uncertainty) -> SharedTerms<'_> {
        let statistical = SharedTerms {
            coefficients: Cow::Borrowed(&self.coefficients),
            correlation: Cow::Borrowed(&self.correlation),
            used: Uncertainty::Statistical,
        };
        let (Uncertainty::Total, Some(rep)) = (asked, self.repeatability.as_ref()) else {
            return statistical;
        };
        let coefficients = self
            .coefficients
            .iter()
            .map(|c| match rep.term(&c.key) {
                Some(t) => CoefficientEstimate {
                    value: t.value,
                    sigma: Some(t.sigma_total),
                    ci95: Some([
                        t.value - Z_95 * t.sigma_total,
                        t.value + Z_95 * t.sigma_total,
                    ]),
                    sigma_colored: None,
                    sigma_data: None,
                    ..c.clone()
                },
                None => c.clone(),
            })
            .collect();
        SharedTerms {
            coefficients: Cow::Owned(coefficients),
            correlation: Cow::Borrowed(&rep.correlation_total),
            used: Uncertainty::Total,
        }
    }
}

/// The two-sided 95 % point of the standard normal, for the interval of a total σ (the
/// between-shot variance is not a residual sum: no Student t applies).
const Z_95: f64 = 1.959_963_984_540_054;

/// Which covariance of a group's shared terms a downstream product (the campaign database, its
/// coefficient figures, `rangefit stability`) takes.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Uncertainty {
    /// The random-effects values and their total σ, which holds the shot-to-shot scatter
    /// ([`Repeatability`]).
    #[default]
    Total,
    /// The joint fit's values and statistical σ's (the measurement noise only).
    Statistical,
}

impl std::fmt::Display for Uncertainty {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Uncertainty::Total => "total",
            Uncertainty::Statistical => "statistical",
        })
    }
}

impl std::str::FromStr for Uncertainty {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "total" => Ok(Uncertainty::Total),
            "statistical" => Ok(Uncertainty::Statistical),
            _ => Err(format!(
                "expected \"total\" or \"statistical\", found \"{s}\""
            )),
        }
    }
}

impl Uncertainty {
    /// What the shared terms are, in words, as reports and notes print it.
    pub fn describe(self) -> &'static str {
        match self {
            Uncertainty::Total => {
                "random-effects values with the total \u{3c3} (statistical and shot-to-shot)"
            }
            Uncertainty::Statistical => "the joint fit's values with the statistical \u{3c3}",
        }
    }
}

/// A group's shared terms as a downstream product takes them ([`GroupFitResult::shared_terms`]).
#[derive(Debug, Clone)]
pub struct SharedTerms<'a> {
    /// The terms.
    pub coefficients: Cow<'a, [CoefficientEstimate]>,
    /// Their correlation (names: term keys).
    pub correlation: Cow<'a, Correlation>,
    /// The covariance actually used (statistical when no repeatability was estimated).
    pub used: Uncertainty,
}

/// The members' agreement on the shared terms before the group is fitted:
/// χ² = Σ_i (θ_i − θ*)ᵀ C_i⁻¹ (θ_i − θ*) on k·(n − 1) degrees of freedom (k terms, n members),
/// χ²-distributed when one set of terms describes every member and the σ's are right (the
/// consistency test of combined independent estimates, e.g. Brandt, *Data Analysis*, 4th ed.,
/// Springer 2014, §9.2).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Consistency {
    /// The χ² of the single-fit estimates about θ*.
    pub chi2: f64,
    /// Its degrees of freedom, k·(n − 1).
    pub dof: usize,
    /// The χ² as a standard normal deviate (Wilson–Hilferty cube-root transformation, Wilson &
    /// Hilferty, *PNAS* 17, 1931): beyond [`INCONSISTENT_Z`] the members disagree.
    pub z: f64,
}

/// Wilson–Hilferty z beyond which the members' single fits disagree: 5 is a one-sided p of 3e-7,
/// far beyond the test's own approximation error and the scatter of a consistent group.
pub const INCONSISTENT_Z: f64 = 5.0;

impl Consistency {
    pub(crate) fn new(chi2: f64, dof: usize) -> Self {
        let nu = dof.max(1) as f64;
        let a = 2.0 / (9.0 * nu);
        let z = ((chi2.max(0.0) / nu).cbrt() - (1.0 - a)) / a.sqrt();
        Consistency { chi2, dof, z }
    }

    /// Whether the members disagree beyond [`INCONSISTENT_Z`].
    pub fn inconsistent(&self) -> bool {
        self.dof > 0 && self.z > INCONSISTENT_Z
    }
}

/// The shot-to-shot scatter of a group's shared terms: the random-effects model θ_i = θ + η_i,
/// η_i ~ N(0, T), T diagonal, fitted to the members' single fits (module
/// [`crate::fit::group::repeatability`] gives the method and its sources).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Repeatability {
    /// The estimator, in words.
    pub method: String,
    /// The members whose single fits took part, in group order.
    pub members: Vec<String>,
    /// Members left out, with why.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub left_out: Vec<LeftOut>,
    /// One entry per free shared term, in the configuration's order.
    pub terms: Vec<RepeatabilityTerm>,
    /// Correlation of the terms' values under the total covariance (names: the term keys).
    pub correlation_total: Correlation,
}

/// A member whose single fit could not take part in the variance-component estimate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LeftOut {
    /// Shot id.
    pub shot: String,
    /// Why, in words.
    pub reason: String,
}

/// The scatter of one shared term between shots.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RepeatabilityTerm {
    /// Config key, e.g. `Cmqs.a0`.
    pub key: String,
    /// The random-effects estimate of the term (the population mean of the shots' values).
    pub value: f64,
    /// Between-shot 1σ τ (REML; 0 when the members agree within their σ's).
    pub tau: f64,
    /// Profile-likelihood 95 % interval of τ.
    pub tau_ci95: [f64; 2],
    /// Share of the members' scatter that is between shots, τ²/(τ² + s²), s² the typical
    /// single-fit variance (0 … 1).
    pub i2: f64,
    /// The fixed-effect 1σ: the joint fit's (statistical) σ of the term.
    pub sigma_statistical: Option<f64>,
    /// 1σ of `value` under the random-effects model (the members' σ's and the between-shot
    /// variance).
    pub sigma_total: f64,
    /// 1σ of a new shot's value, √(σ_total² + τ²).
    pub sigma_prediction: f64,
    /// 95 % interval of a new shot's value, `value ± t_{n−2} σ_prediction` (n members).
    pub prediction_ci95: [f64; 2],
}

impl Repeatability {
    /// The entry of a term by config key.
    pub fn term(&self, key: &str) -> Option<&RepeatabilityTerm> {
        self.terms.iter().find(|t| t.key == key)
    }
}
