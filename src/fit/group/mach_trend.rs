//! Mach trend of a multiple fit: do the members disagree with the group's model in a way that grows
//! with their Mach number? The symptom of a group whose model is too simple for its Mach span (no
//! Mach terms over a wide Mach bin).
//!
//! For each aerodynamic "α-power" of the group model — the coefficient `C` and α_t exponent `a` of
//! a free term, e.g. `Cm` with `a = 1` (`C_mα`) — the Mach-collapsed value
//! `c_{C,a}(M) = Σ_b c_{C,a,b} (M − M_ref)^b` is taken from each member's **single** fit at that
//! member's mean Mach `M̄_i` (its own terms and `M_ref`) and from the **group** fit at the same Mach.
//! Their difference `d_i = ĉ_i(M̄_i) − ĉ_group(M̄_i)` is what the shared model fails to explain of
//! member `i`. With the single fit's variance `σ_i²` (delta method on its χ²_ν-scaled covariance)
//! the weighted least-squares straight line `d = d̄ + s (M − M̄_w)` has slope
//! `s = Σ w_i (M̄_i − M̄_w) d_i / Σ w_i (M̄_i − M̄_w)²`, `w_i = 1/σ_i²`, of variance
//! `σ_s² = 1 / Σ w_i (M̄_i − M̄_w)²` (straight-line fit with known σ's: Bevington & Robinson, *Data
//! Reduction and Error Analysis for the Physical Sciences*, 3rd ed., 2003, ch. 6), and
//! `z = s/σ_s` is standard normal when the group model describes every member. Two members are
//! enough: then `z = (d₂ − d₁)/√(σ₁² + σ₂²)`.
//!
//! `σ_i²` is the single fit's variance alone. The group estimate is (nearly) a weighted mean of the
//! members' information, so `cov(ĉ_i, ĉ_group) ≈ var(ĉ_group)` and `var(d_i) ≈ σ_i² − var(ĉ_group)
//! ≤ σ_i²`: the test is conservative (|z| smaller than its exact value).
//!
//! Why not the members' χ² excess over their single fits, regressed on Mach: a group without Mach
//! terms settles between its members, so every member's excess is large and the excess is U-shaped
//! in Mach (largest at both ends), with no slope for a straight line to find — nothing at all with
//! two members. The signed difference `d_i` trends monotonically.
//!
//! The flag fires when `|z| >` [`TREND_Z_MIN`] for any tested α-power (Bonferroni over them), and
//! names the trending terms with their remedy: a Mach term on each (`Cm.a1m1`, `CN.a1m1`…) or
//! narrower Mach bins.

use crate::fit::result::{CoefficientEstimate, FitResult, Flag, FlagKind};
use crate::physics::aero::exponent_key;
use crate::physics::Coefficient;

/// |z| of the slope beyond which the members' disagreement with the group trends with Mach. Under
/// the null z is standard normal (conservatively, see the module page): two-sided
/// `P(|z| > 4) = 6.3e-5` per tested α-power, so with the at most 14 α-powers a model can hold
/// (Bonferroni) a group that the model does describe is flagged with probability below 1e-3. The
/// margin also keeps the test quiet when the single fits' σ are optimistic by the factor 1.5–2 that
/// coloured residuals can give (then a true 2–2.7σ slope).
pub const TREND_Z_MIN: f64 = 4.0;

/// One member in a [`TrendTest`]: its single fit's Mach-collapsed value against the group's.
#[derive(Debug, Clone, PartialEq)]
pub struct TrendMember {
    /// Shot id.
    pub shot: String,
    /// Mean Mach number of its stations.
    pub mach: f64,
    /// Its single fit's value at that Mach number.
    pub single: f64,
    /// That value's 1σ.
    pub sigma: f64,
    /// The group's value at that Mach number.
    pub group: f64,
}

/// The test of one α-power of the group model.
#[derive(Debug, Clone, PartialEq)]
pub struct TrendTest {
    /// The coefficient.
    pub coefficient: Coefficient,
    /// Exponent of α_t.
    pub alpha_power: u32,
    /// The members used.
    pub members: Vec<TrendMember>,
    /// Slope of the difference (single − group) per unit Mach.
    pub slope_per_mach: f64,
    /// Its 1σ.
    pub slope_sigma: f64,
    /// `slope_per_mach / slope_sigma`.
    pub z: f64,
}

impl TrendTest {
    /// The α-power as a config-style label, e.g. `Cm.a1` (the Mach-collapsed value).
    pub fn label(&self) -> String {
        format!("{}.{}", self.coefficient, exponent_key(self.alpha_power, 0))
    }

    /// The key of the Mach term that would remedy the trend, e.g. `Cm.a1m1`.
    pub fn remedy_key(&self) -> String {
        format!("{}.{}", self.coefficient, exponent_key(self.alpha_power, 1))
    }

    /// Whether the trend is significant ([`TREND_Z_MIN`]).
    pub fn significant(&self) -> bool {
        self.z.abs() > TREND_Z_MIN
    }
}

/// Mean Mach number over a fit's stations (the middle of its Mach range without stations).
fn mean_mach(fit: &FitResult) -> f64 {
    if fit.stations.is_empty() {
        return 0.5 * (fit.mach_range[0] + fit.mach_range[1]);
    }
    fit.stations.iter().map(|s| s.mach).sum::<f64>() / fit.stations.len() as f64
}

/// The terms of `fit` of coefficient `c` and α exponent `a`.
fn alpha_terms(fit: &FitResult, c: Coefficient, a: u32) -> Vec<&CoefficientEstimate> {
    fit.coefficients
        .iter()
        .filter(|t| t.coefficient == c && t.alpha_form.is_power() && t.alpha_power == a)
        .collect()
}

/// `c_{C,a}(M)` of `fit` and its delta-method variance (`None` when a free term in it has no σ,
/// e.g. at a bound, or the covariance does not cover it).
fn collapsed(fit: &FitResult, c: Coefficient, a: u32, mach: f64) -> Option<(f64, f64)> {
    let terms = alpha_terms(fit, c, a);
    if terms.is_empty() {
        return None;
    }
    let x = mach - fit.mach_ref;
    let mut value = 0.0;
    // (gradient weight, σ, index in the correlation matrix) of each free term.
    let mut free = Vec::new();
    for t in &terms {
        let w = x.powi(t.mach_power as i32);
        value += t.value * w;
        if t.fixed {
            continue;
        }
        let sigma = t.sigma.filter(|s| s.is_finite())?;
        let idx = fit.correlation.names.iter().position(|n| *n == t.key);
        free.push((w, sigma, idx));
    }
    let mut var = 0.0;
    for (p, &(wi, si, ii)) in free.iter().enumerate() {
        for (q, &(wj, sj, ij)) in free.iter().enumerate() {
            let rho = if p == q {
                1.0
            } else {
                // Two free terms need their correlation; without it there is no variance.
                let (i, j) = (ii?, ij?);
                *fit.correlation.matrix.get(i)?.get(j)?
            };
            var += wi * wj * si * sj * rho;
        }
    }
    (var.is_finite() && var > 0.0 && value.is_finite()).then_some((value, var))
}

/// The trend test of every α-power of the group model. `singles[i]` is member `i`'s single fit and
/// `group` any member's result under the shared terms (its coefficients and `mach_ref` are the
/// group's). Single fits that did not converge are left out; an α-power with fewer than two usable
/// members at distinct Mach numbers is not tested.
pub fn trend_tests(singles: &[FitResult], group: &FitResult) -> Vec<TrendTest> {
    let mut powers: Vec<(Coefficient, u32)> = group
        .coefficients
        .iter()
        .filter(|t| !t.fixed && t.alpha_form.is_power())
        .map(|t| (t.coefficient, t.alpha_power))
        .collect();
    powers.sort();
    powers.dedup();
    let mut out = Vec::new();
    for (c, a) in powers {
        let mut members = Vec::new();
        for s in singles.iter().filter(|s| s.status.is_success()) {
            let m = mean_mach(s);
            let (Some((v, var)), Some((g, _))) = (collapsed(s, c, a, m), collapsed(group, c, a, m))
            else {
                continue;
            };
            members.push(TrendMember {
                shot: s.shot.clone(),
                mach: m,
                single: v,
                sigma: var.sqrt(),
                group: g,
            });
        }
        if members.len() < 2 {
            continue;
        }
        let w: Vec<f64> = members.iter().map(|m| 1.0 / (m.sigma * m.sigma)).collect();
        let sw: f64 = w.iter().sum();
        let mw = members.iter().zip(&w).map(|(m, w)| w * m.mach).sum::<f64>() / sw;
        let sxx: f64 = members
            .iter()
            .zip(&w)
            .map(|(m, w)| w * (m.mach - mw).powi(2))
            .sum();
        if !(sxx > 0.0 && sxx.is_finite()) {
            continue;
        }
        let sxd: f64 = members
            .iter()
            .zip(&w)
            .map(|(m, w)| w * (m.mach - mw) * (m.single - m.group))
            .sum();
        let slope = sxd / sxx;
        let slope_sigma = (1.0 / sxx).sqrt();
        out.push(TrendTest {
            coefficient: c,
            alpha_power: a,
            members,
            slope_per_mach: slope,
            slope_sigma,
            z: slope / slope_sigma,
        });
    }
    out
}

/// The [`FlagKind::MachTrend`] flag of a group fit, when some α-power trends significantly (see the
/// module page); `None` otherwise.
pub fn mach_trend_flag(singles: &[FitResult], group: &FitResult) -> Option<Flag> {
    let mut sig: Vec<TrendTest> = trend_tests(singles, group)
        .into_iter()
        .filter(TrendTest::significant)
        .collect();
    if sig.is_empty() {
        return None;
    }
    sig.sort_by(|a, b| b.z.abs().total_cmp(&a.z.abs()));
    let worst = &sig[0];
    let (lo, hi) = (
        worst
            .members
            .iter()
            .min_by(|a, b| a.mach.total_cmp(&b.mach))?,
        worst
            .members
            .iter()
            .max_by(|a, b| a.mach.total_cmp(&b.mach))?,
    );
    let others: Vec<String> = sig[1..]
        .iter()
        .map(|t| format!("{} z = {:+.1}", t.label(), t.z))
        .collect();
    let (chi2, dof) = singles
        .iter()
        .filter(|s| s.status.is_success())
        .fold((0.0, 0usize), |(c, d), s| (c + s.chi2, d + s.dof));
    let pooled = if dof > 0 {
        format!(" (pooled single fits {:.2})", chi2 / dof as f64)
    } else {
        String::new()
    };
    let remedy: Vec<String> = sig.iter().map(TrendTest::remedy_key).collect();
    Some(Flag {
        kind: FlagKind::MachTrend,
        message: format!(
            "the members disagree with the group's model in a trend with Mach: single-fit {} = {:.4} at M {:.2} ({}) … {:.4} at M {:.2} ({}) against the group's {:.4} … {:.4}; slope of the difference {:+.4} ± {:.2e} per Mach, z = {:+.1}{}{}; group χ²_ν = {:.2}{}: the model lacks the Mach dependence of the data and its shared estimates are biased: add Mach terms (e.g. {}) or narrow the Mach bins",
            worst.label(),
            lo.single,
            lo.mach,
            lo.shot,
            hi.single,
            hi.mach,
            hi.shot,
            lo.group,
            hi.group,
            worst.slope_per_mach,
            worst.slope_sigma,
            worst.z,
            if others.is_empty() { "" } else { "; also " },
            others.join(", "),
            group.reduced_chi2,
            pooled,
            remedy.join(", "),
        ),
    })
}
