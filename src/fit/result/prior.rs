//! What a fit with priors says of them: per prior its posterior, how much of the answer the
//! data gave, and the prior–data conflict test ([`crate::fit::assess::priors`]).

use serde::{Deserialize, Serialize};

/// One prior of the fit and what the fit made of it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PriorEstimate {
    /// The prior's name: a term key (`Cm.a1`), `Cmqs(α_t 10°, M 2)`, `Cmqs,eff(A 5°, M 2)`.
    pub name: String,
    /// Where it was written (`[priors]`, `prior[0]`, `cfd.csv line 4`).
    pub source: String,
    /// Prior value.
    pub value: f64,
    /// Prior 1σ.
    pub sigma: f64,
    /// The fitted model's value of the same quantity.
    pub posterior: f64,
    /// Its 1σ (the scaled covariance: data information over the reduced χ², priors as stated).
    pub sigma_posterior: Option<f64>,
    /// The 1σ the data alone give it (absent when the data alone do not determine the model).
    pub sigma_data: Option<f64>,
    /// The data's share of the answer, `1 − σ_post²/σ²` (0: all from the prior, 1: all from the
    /// data).
    pub data_share: Option<f64>,
    /// The prior's normalised residual at the posterior, `(posterior − value)/√(σ² − σ_post²)`:
    /// N(0, 1) when prior and data agree (absent when the data do not bear on it).
    pub z: Option<f64>,
}

/// The prior–data conflict test: the priors' residuals at the posterior against their own
/// covariance `Σ_p − A C_post Aᵀ`, a χ² of `dof` degrees of freedom when prior and data agree.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PriorTest {
    /// The statistic `eᵀ R⁺ e`.
    pub chi2: f64,
    /// Its degrees of freedom: the directions the data bear on.
    pub dof: usize,
    /// Probability of a χ² at least this large when prior and data agree.
    pub p_value: f64,
    /// The p-value below which the fit is flagged `prior_conflict`.
    pub threshold: f64,
}
