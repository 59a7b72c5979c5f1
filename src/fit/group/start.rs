//! The start of a multiple fit from its members' single fits, by combining their information.
//!
//! Each converged single fit i gives the shared terms θ_i with covariance C_i (its unscaled
//! Cramér–Rao covariance: the stated σ's, which is how the joint problem weighs the residuals),
//! and the covariance of its own state x_i with them. For a linear model the joint least-squares
//! estimate of the shared terms is the information-weighted mean
//!
//! θ* = (Σ C_i⁻¹)⁻¹ Σ C_i⁻¹ θ_i,
//!
//! and each member's state at θ* is its conditional mean
//!
//! x_i* = x_i + C_xθ,i C_θθ,i⁻¹ (θ* − θ_i)
//!
//! (the Gaussian conditioning formula, e.g. Tarantola, *Inverse Problem Theory*, SIAM 2005,
//! §3.2; the combination of independent estimates is the "sequential" least squares of
//! Bierman, *Factorization Methods for Discrete Sequential Estimation*, 1977, ch. II). The shift
//! of the states matters as much as the mean: with the states left at their single-fit values a
//! change of the shared terms leaves every member out of phase, and the solver spends its first
//! iterations re-phasing them. The joint problem is nonlinear, so this is a start, not the answer;
//! the caller compares it with the simpler starts by χ².

use crate::fit::config::{StateParam, TermKey};
use crate::fit::result::group::Consistency;
use crate::fit::result::FitResult;
use nalgebra::{DMatrix, DVector};

/// Largest |M_ref − M_ref,group| at which two reference Mach numbers count as the same (they are
/// written rounded to 0.01; anything closer than rounding is the same reference).
const MACH_REF_SAME: f64 = 1e-9;

/// The information-weighted start: shared terms (in the order of `free`) and, per member, its
/// state in file units (the order of [`StateParam::ALL`]).
#[derive(Debug, Clone, PartialEq)]
pub struct InformationStart {
    /// θ*, one value per free shared term.
    pub terms: Vec<f64>,
    /// x_i* per member, file units (m, m/s, deg, rad/s).
    pub states: Vec<[f64; 12]>,
    /// How well the members' single fits agree on the shared terms.
    pub consistency: Consistency,
}

/// One member's estimate of the shared terms, with what conditioning its state needs.
struct MemberInfo {
    theta: DVector<f64>,
    /// Unscaled covariance of θ (CRB).
    c_tt: DMatrix<f64>,
    /// Scaled covariance of θ and its state columns (the scale cancels in C_xθ C_θθ⁻¹).
    c_tt_scaled: DMatrix<f64>,
    /// Scaled C_xθ: one row per state parameter (zero rows for states not fitted).
    c_xt_scaled: DMatrix<f64>,
    /// The single-fit state, file units.
    state: [f64; 12],
}

fn member_info(fit: &FitResult, free: &[TermKey], mach_ref: f64) -> Option<MemberInfo> {
    if !fit.status.is_success() {
        return None;
    }
    // A different reference Mach changes what the lower-order terms mean when any term depends
    // on Mach: then the estimates are not of the same quantities.
    let mach_terms = fit.coefficients.iter().any(|c| c.mach_power > 0);
    if mach_terms && (fit.mach_ref - mach_ref).abs() > MACH_REF_SAME {
        return None;
    }
    let names = &fit.correlation.names;
    let rho = |a: usize, b: usize| fit.correlation.matrix.get(a)?.get(b).copied();
    let k = free.len();
    let mut idx = Vec::with_capacity(k);
    let mut theta = DVector::zeros(k);
    let mut crb = Vec::with_capacity(k);
    let mut scaled = Vec::with_capacity(k);
    for (a, term) in free.iter().enumerate() {
        let key = term.key();
        let est = fit.term(&key)?;
        let pos = names.iter().position(|n| *n == key)?;
        let (s_crb, s) = (est.sigma_crb?, est.sigma?);
        if !(s_crb.is_finite() && s_crb > 0.0 && s.is_finite() && s > 0.0) {
            return None;
        }
        idx.push(pos);
        theta[a] = est.value;
        crb.push(s_crb);
        scaled.push(s);
    }
    let mut c_tt = DMatrix::zeros(k, k);
    let mut c_tt_scaled = DMatrix::zeros(k, k);
    for a in 0..k {
        for b in 0..k {
            let r = rho(idx[a], idx[b])?;
            c_tt[(a, b)] = r * crb[a] * crb[b];
            c_tt_scaled[(a, b)] = r * scaled[a] * scaled[b];
        }
    }
    let mut state = [0.0; 12];
    let mut c_xt_scaled = DMatrix::zeros(12, k);
    for (j, p) in StateParam::ALL.into_iter().enumerate() {
        let est = fit
            .initial_state
            .values
            .iter()
            .find(|v| v.name == p.name())?;
        state[j] = est.value;
        let (Some(sx), false) = (est.sigma, est.fixed) else {
            continue;
        };
        let Some(pos) = names.iter().position(|n| n == p.name()) else {
            continue;
        };
        if !sx.is_finite() {
            return None;
        }
        for a in 0..k {
            c_xt_scaled[(j, a)] = rho(pos, idx[a])? * sx * scaled[a];
        }
    }
    Some(MemberInfo {
        theta,
        c_tt,
        c_tt_scaled,
        c_xt_scaled,
        state,
    })
}

/// The information-weighted start of a group, or `None` when any member cannot contribute
/// (not converged, a free term without a covariance, at a bound, or a different reference Mach)
/// or the combined information is singular.
pub fn information_start(
    singles: &[FitResult],
    free: &[TermKey],
    mach_ref: f64,
) -> Option<InformationStart> {
    let k = free.len();
    if k == 0 || singles.is_empty() {
        return None;
    }
    let infos: Vec<MemberInfo> = singles
        .iter()
        .map(|s| member_info(s, free, mach_ref))
        .collect::<Option<_>>()?;
    combine(&infos)
}

/// θ* and the conditional states from the members' estimates (module doc).
fn combine(infos: &[MemberInfo]) -> Option<InformationStart> {
    let k = infos.first()?.theta.len();
    let mut info = DMatrix::zeros(k, k);
    let mut rhs = DVector::zeros(k);
    let mut inverses = Vec::with_capacity(infos.len());
    for m in infos {
        let inv = m.c_tt.clone().cholesky()?.inverse();
        rhs += &inv * &m.theta;
        info += &inv;
        inverses.push(inv);
    }
    let terms = info.cholesky()?.solve(&rhs);
    if terms.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let mut chi2 = 0.0;
    for (m, inv) in infos.iter().zip(&inverses) {
        let d = &m.theta - &terms;
        chi2 += d.dot(&(inv * &d));
    }
    let consistency = Consistency::new(chi2, k * (infos.len() - 1));
    let mut states = Vec::with_capacity(infos.len());
    for m in infos {
        let gain = m
            .c_tt_scaled
            .clone()
            .cholesky()?
            .solve(&(&terms - &m.theta));
        let shift = &m.c_xt_scaled * gain;
        let mut x = m.state;
        for (j, v) in x.iter_mut().enumerate() {
            *v += shift[j];
        }
        if x.iter().any(|v| !v.is_finite()) {
            return None;
        }
        states.push(x);
    }
    Some(InformationStart {
        terms: terms.iter().copied().collect(),
        states,
        consistency,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A member with one shared term θ (CRB σ `sigma`, scaled σ twice that) and one fitted
    /// state x (scaled σ `sx`) correlated with it at `rho`.
    fn member(theta: f64, sigma: f64, x: f64, sx: f64, rho: f64) -> MemberInfo {
        let mut c_xt_scaled = DMatrix::zeros(12, 1);
        c_xt_scaled[(0, 0)] = rho * sx * 2.0 * sigma;
        let mut state = [0.0; 12];
        state[0] = x;
        MemberInfo {
            theta: DVector::from_element(1, theta),
            c_tt: DMatrix::from_element(1, 1, sigma * sigma),
            c_tt_scaled: DMatrix::from_element(1, 1, 4.0 * sigma * sigma),
            c_xt_scaled,
            state,
        }
    }

    #[test]
    fn inverse_variance_mean_and_conditional_states() {
        // σ 1 and 2: weights 1 and 1/4 → θ* = (1·1 + 0.25·2)/1.25 = 1.2.
        let a = member(1.0, 1.0, 10.0, 0.5, 0.8);
        let b = member(2.0, 2.0, 20.0, 1.0, -0.5);
        let s = combine(&[a, b]).expect("a start");
        assert!((s.terms[0] - 1.2).abs() < 1e-12, "{:?}", s.terms);
        // x* = x + ρ σx/σθ (θ* − θ), in scaled σ's (2σ for θ).
        let xa = 10.0 + 0.8 * 0.5 / 2.0 * (1.2 - 1.0);
        let xb = 20.0 + -0.5 * 1.0 / 4.0 * (1.2 - 2.0);
        assert!((s.states[0][0] - xa).abs() < 1e-12);
        assert!((s.states[1][0] - xb).abs() < 1e-12);
        // States not fitted stay where they were.
        assert_eq!(s.states[0][1], 0.0);
        // χ² = (1 − 1.2)²/1 + (2 − 1.2)²/4 = 0.2 on 1 dof: consistent.
        assert!((s.consistency.chi2 - 0.2).abs() < 1e-12);
        assert_eq!(s.consistency.dof, 1);
        assert!(!s.consistency.inconsistent());
        // Ten σ apart: inconsistent.
        let far = combine(&[
            member(0.0, 1.0, 0.0, 1.0, 0.0),
            member(10.0, 1.0, 0.0, 1.0, 0.0),
        ]);
        assert!(far.expect("a start").consistency.inconsistent());
    }

    #[test]
    fn wilson_hilferty_matches_known_quantiles() {
        // χ²(10) upper 5 % point 18.307 → z ≈ 1.645; χ²(100) median 99.33 → z ≈ 0.
        assert!((Consistency::new(18.307, 10).z - 1.645).abs() < 0.01);
        assert!(Consistency::new(99.334, 100).z.abs() < 0.01);
    }

    #[test]
    fn singular_information_gives_no_start() {
        let mut a = member(1.0, 1.0, 10.0, 0.5, 0.8);
        a.c_tt[(0, 0)] = 0.0;
        assert!(combine(&[a]).is_none());
        assert!(combine(&[]).is_none());
    }
}
