//! The stability analysis of one fit as written to `<id>.stability.json` / `.csv` (schema in
//! `docs/stability.md`).

use super::answer::{
    answer_all, question, LimitCycleAnswer, Question, QuestionSettings, MIN_SAMPLES, UP_TO_MAX_DEG,
};
pub use super::source::{About, FitKind, StabilitySource, GROUP_SPREAD_NOTE};
use super::{LimitCycle, StabilityBody};
use crate::fit::result::group::Uncertainty;
use crate::input::SettingError;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;

/// Mach points of the default grid over the fit's Mach span.
pub const DEFAULT_MACH_POINTS: usize = 5;
/// Default amplitudes of the table, deg.
pub const DEFAULT_AMPLITUDES_DEG: [f64; 4] = [2.0, 5.0, 10.0, 15.0];

/// What to tabulate and ask.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct AnalysisSettings {
    /// Mach numbers (empty: [`DEFAULT_MACH_POINTS`] evenly over the fit's Mach span).
    pub machs: Vec<f64>,
    /// Amplitudes, deg (empty: [`DEFAULT_AMPLITUDES_DEG`]).
    pub amplitudes_deg: Vec<f64>,
    /// The limit-cycle question ([`super::answer`]).
    pub question: QuestionSettings,
}

impl AnalysisSettings {
    /// The settings' ranges: Mach numbers finite and ≥ 0, amplitudes in (0, 90) deg, the
    /// question's range in (0, [`UP_TO_MAX_DEG`]], at least [`MIN_SAMPLES`] samples.
    pub fn validate(&self) -> Result<(), SettingError> {
        if let Some(m) = self.machs.iter().find(|m| !(m.is_finite() && **m >= 0.0)) {
            return Err(SettingError::new(
                "mach",
                format!("each Mach number must be finite and ≥ 0, found {m}"),
            ));
        }
        if let Some(a) = self
            .amplitudes_deg
            .iter()
            .find(|a| !(a.is_finite() && **a > 0.0 && **a < 90.0))
        {
            return Err(SettingError::new(
                "amplitudes",
                format!("each amplitude must be in (0, 90) deg, found {a}"),
            ));
        }
        let q = &self.question;
        if let Some(u) = q.up_to_deg {
            if !(u.is_finite() && u > 0.0 && u <= UP_TO_MAX_DEG) {
                return Err(SettingError::new(
                    "up_to",
                    format!("the amplitude range must be in (0, {UP_TO_MAX_DEG}] deg, found {u}"),
                ));
            }
        }
        if q.samples < MIN_SAMPLES {
            return Err(SettingError::new(
                "samples",
                format!(
                    "at least {MIN_SAMPLES} samples are needed for a 5 % point, found {}",
                    q.samples
                ),
            ));
        }
        Ok(())
    }
}

/// The default Mach grid: `n` points evenly from the low to the high end of `range`, rounded to
/// 1e-3 but kept inside the range (the ends are the range's own values).
pub fn default_machs(range: [f64; 2], n: usize) -> Vec<f64> {
    // `max`/`min`, not `clamp`: a reversed or NaN range gives odd points, not a panic.
    let r = |v: f64| ((v * 1000.0).round() / 1000.0).max(range[0]).min(range[1]);
    if n < 2 || (range[1] - range[0]).abs() < 1e-6 {
        return vec![r(0.5 * (range[0] + range[1]))];
    }
    (0..n)
        .map(|i| r(range[0] + (range[1] - range[0]) * i as f64 / (n - 1) as f64))
        .collect()
}

/// One row of the table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StabilityRow {
    /// Mach number.
    pub mach: f64,
    /// Amplitude, deg.
    pub amplitude_deg: f64,
    /// Planar effective damping `C_mqs,eff(A, M)`.
    pub cmqs_eff: f64,
    /// Its 1σ.
    pub cmqs_eff_sigma: Option<f64>,
    /// Circular-motion damping `C_mqs(A, M)`.
    pub cmqs_circular: f64,
    /// Its 1σ.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cmqs_circular_sigma: Option<f64>,
    /// `C_D = C_A0(M)` used in ξ.
    pub cd: f64,
    /// `C_Lα = C_Nα − C_A0` used in ξ, 1/rad.
    pub cl_alpha: f64,
    /// Dynamic-stability indicator ξ (> 0: the amplitude grows).
    pub xi: f64,
    /// Its 1σ.
    pub xi_sigma: Option<f64>,
    /// Amplitude growth per metre λ, 1/m.
    pub growth_per_m: f64,
    /// Its 1σ, 1/m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub growth_per_m_sigma: Option<f64>,
    /// Logarithmic growth per pitch cycle `λ L` (`None`: statically unstable, no cycle).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub growth_per_cycle: Option<f64>,
    /// Beyond the data (amplitude above the measured α_t, or Mach outside the stations').
    pub extrapolated: bool,
    /// About a trim: the trim at this Mach, deg (the amplitude is about it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub alpha_eq_deg: Option<f64>,
}

/// One limit cycle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LimitCycleRow {
    /// Mach number.
    pub mach: f64,
    /// Amplitude `A*`, deg.
    pub amplitude_deg: f64,
    /// Implicit-function 1σ, deg.
    pub sigma_deg: Option<f64>,
    /// Stable (`∂ξ/∂A < 0`).
    pub stable: bool,
    /// `A*` above the measured α_t or Mach outside the stations'.
    pub extrapolated: bool,
}

/// The stability analysis of one fit (`<id>.stability.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StabilityResult {
    /// Tool name and version.
    pub tool: String,
    /// Shot id or group name.
    pub source: String,
    /// `shot` or `group`.
    pub source_kind: FitKind,
    /// Reference Mach of the fit.
    pub mach_ref: f64,
    /// Mach range of the fit's stations.
    pub mach_range: [f64; 2],
    /// Model α_t range at the stations, deg.
    pub alpha_t_range_deg: [f64; 2],
    /// The trim the analysis is about (absent: about α_t = 0); every amplitude, ξ and limit
    /// cycle is then about it ([`super::trim`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub about: Option<About>,
    /// m, D, I_y.
    pub body: StabilityBody,
    /// Air density, kg/m³.
    pub density_kg_m3: f64,
    /// `m D²/(2 I_y)`.
    pub inertia_factor: f64,
    /// `ρ S/(4m)`, 1/m.
    pub growth_factor_per_m: f64,
    /// Mach numbers analysed (a Mach with no entry in `limit_cycles`: the point estimate's ξ has
    /// no zero in (0, 90°); what the data say is `limit_cycles_answer`).
    pub machs: Vec<f64>,
    /// Table amplitudes, deg.
    pub amplitudes_deg: Vec<f64>,
    /// The table, Mach-major.
    pub table: Vec<StabilityRow>,
    /// The zeros of the point estimate's ξ in (0, 90°), by Mach then amplitude, with their
    /// delta-method σ (kept for compatibility: `limit_cycles_answer` is what the data decide).
    pub limit_cycles: Vec<LimitCycleRow>,
    /// The limit-cycle question as asked (amplitude range, samples, seed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub limit_cycle_question: Option<Question>,
    /// The answer per Mach, from the sampled coefficient distribution ([`super::answer`]).
    #[serde(default)]
    pub limit_cycles_answer: Vec<LimitCycleAnswer>,
    /// An external effective-damping table compared with the fit (`--compare`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub comparison: Vec<ComparisonRow>,
    /// Remarks (always written, empty when there are none).
    #[serde(default)]
    pub notes: Vec<String>,
    /// A group's: the covariance of the shared terms taken, `total` (random-effects values, σ
    /// with the shot-to-shot scatter) or `statistical` (the joint fit's); absent for a shot.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub uncertainty: Option<Uncertainty>,
}

/// Tabulate a source.
pub fn analyse(src: &StabilitySource, settings: &AnalysisSettings) -> StabilityResult {
    let m = &src.model;
    let machs = if settings.machs.is_empty() {
        default_machs(src.mach_range, DEFAULT_MACH_POINTS)
    } else {
        settings.machs.clone()
    };
    let amplitudes_deg = if settings.amplitudes_deg.is_empty() {
        DEFAULT_AMPLITUDES_DEG.to_vec()
    } else {
        settings.amplitudes_deg.clone()
    };
    let mut notes = src.notes.clone();
    // About a trim, a Mach number where the trim is not followed (it vanished or moved to
    // another root) has no analysis.
    let (machs, lost): (Vec<f64>, Vec<f64>) = machs
        .into_iter()
        .partition(|&mach| src.about.is_none() || m.trim_rad(mach).is_some());
    if !lost.is_empty() {
        let list: Vec<String> = lost.iter().map(|m| format!("{m:.3}")).collect();
        notes.push(format!(
            "no statically stable trim of C_m near the one analysed at M {}: those Mach numbers are left out",
            list.join(", ")
        ));
    }
    let mut table = vec![];
    let mut limit_cycles = vec![];
    let mut nominal = Vec::with_capacity(machs.len());
    for &mach in &machs {
        let alpha_eq_deg = src
            .about
            .as_ref()
            .and_then(|_| m.trim_rad(mach))
            .map(f64::to_degrees);
        for &a_deg in &amplitudes_deg {
            let a = a_deg.to_radians();
            let eff = m.cmqs_planar(a, mach);
            let circ = m.cmqs_circular(a, mach);
            let xi = m.xi(a, mach);
            let lam = m.growth_per_m(a, mach);
            table.push(StabilityRow {
                mach,
                amplitude_deg: a_deg,
                cmqs_eff: eff.value,
                cmqs_eff_sigma: eff.sigma,
                cmqs_circular: circ.value,
                cmqs_circular_sigma: circ.sigma,
                cd: m.drag(mach).value,
                cl_alpha: m.lift_slope(mach).value,
                xi: xi.value,
                xi_sigma: xi.sigma,
                growth_per_m: lam.value,
                growth_per_m_sigma: lam.sigma,
                growth_per_cycle: m.growth_per_cycle(a, mach),
                extrapolated: src.extrapolated(a_deg, mach),
                alpha_eq_deg,
            });
        }
        let cycles = m.limit_cycles(mach);
        limit_cycles.extend(cycles.iter().map(|lc| limit_cycle_row(src, lc)));
        nominal.push((mach, cycles));
    }
    let q = question(src, &settings.question);
    let limit_cycles_answer = answer_all(src, &q, &nominal);
    if m.coefficients.covariance.iter().any(|v| !v.is_finite()) {
        notes.push(
            "the terms' covariance has a non-finite entry: that term was not sampled, and the limit-cycle answer understates the uncertainty".to_string(),
        );
    }
    if m.coefficients.terms.iter().all(|t| t.sigma.is_none()) {
        notes.push(
            "no term has a \u{3c3} (all held or on a bound): the limit-cycle answer is the point estimate's, not a probability".to_string(),
        );
    }
    StabilityResult {
        tool: format!("rangefit {}", env!("CARGO_PKG_VERSION")),
        source: src.name.clone(),
        source_kind: src.kind,
        mach_ref: m.coefficients.mach_ref,
        mach_range: src.mach_range,
        alpha_t_range_deg: src.alpha_t_range_deg,
        about: src.about.clone(),
        body: m.body,
        density_kg_m3: m.density_kg_m3,
        inertia_factor: m.body.inertia_factor(),
        growth_factor_per_m: m.growth_factor_per_m(),
        machs,
        amplitudes_deg,
        table,
        limit_cycles,
        limit_cycle_question: Some(q),
        limit_cycles_answer,
        comparison: vec![],
        notes,
        uncertainty: src.uncertainty,
    }
}

/// A limit cycle as a row of the result.
pub fn limit_cycle_row(src: &StabilitySource, lc: &LimitCycle) -> LimitCycleRow {
    let a_deg = lc.amplitude_rad.to_degrees();
    LimitCycleRow {
        mach: lc.mach,
        amplitude_deg: a_deg,
        sigma_deg: lc.sigma_rad.map(f64::to_degrees),
        stable: lc.stable,
        extrapolated: src.extrapolated(a_deg, lc.mach),
    }
}

impl StabilityResult {
    /// The table as CSV: a header and one row per `(mach, amplitude)`; empty fields for `None`.
    pub fn to_csv(&self) -> String {
        let mut s = String::from(
            "mach,amplitude_deg,cmqs_eff,cmqs_eff_sigma,cmqs_circular,cmqs_circular_sigma,cd,cl_alpha,xi,xi_sigma,growth_per_m,growth_per_m_sigma,growth_per_cycle,extrapolated",
        );
        // About a trim, each row's trim (a last column, so that files about 0° keep their form).
        let about = self.about.is_some();
        s.push_str(if about { ",alpha_eq_deg\n" } else { "\n" });
        let o = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v}"));
        for r in &self.table {
            let _ = writeln!(
                s,
                "{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
                r.mach,
                r.amplitude_deg,
                r.cmqs_eff,
                o(r.cmqs_eff_sigma),
                r.cmqs_circular,
                o(r.cmqs_circular_sigma),
                r.cd,
                r.cl_alpha,
                r.xi,
                o(r.xi_sigma),
                r.growth_per_m,
                o(r.growth_per_m_sigma),
                o(r.growth_per_cycle),
                r.extrapolated
            );
            if about {
                s.pop();
                let _ = writeln!(s, ",{}", o(r.alpha_eq_deg));
            }
        }
        s
    }
}

/// One compared point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ComparisonRow {
    /// Mach number.
    pub mach: f64,
    /// Amplitude, deg.
    pub amplitude_deg: f64,
    /// The table's source text.
    pub source: String,
    /// The table's effective damping.
    pub cmqs_table: f64,
    /// Its 1σ, if given.
    pub cmqs_table_sigma: Option<f64>,
    /// The fit's `C_mqs,eff` there.
    pub cmqs_fit: f64,
    /// Its 1σ.
    pub cmqs_fit_sigma: Option<f64>,
    /// Fit − table.
    pub difference: f64,
    /// The difference in units of the combined σ `√(σ_fit² + σ_table²)` (`None` without σ).
    pub difference_sigma: Option<f64>,
    /// The point lies beyond the fit's data.
    pub extrapolated: bool,
    /// The row's Mach number lies outside the fit's Mach range: the fit says nothing there, so
    /// the row gets no z-score (`difference_sigma` is null) and figures leave it out.
    #[serde(default)]
    pub outside_mach_range: bool,
}
