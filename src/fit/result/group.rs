//! The result of a multiple fit, as written to `<name>.group.json`.

use crate::fit::result::{CoefficientEstimate, Correlation, FitResult, FitStatus, Flag};
use serde::{Deserialize, Serialize};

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
    /// Wall time, s.
    pub elapsed_s: f64,
}

impl GroupFitResult {
    /// The estimate of a shared term by config key (`Cmqs.a2`).
    pub fn term_estimate(&self, key: &str) -> Option<&CoefficientEstimate> {
        self.coefficients.iter().find(|c| c.key == key)
    }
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
