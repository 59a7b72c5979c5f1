//! What the range added to what was known: the result blocks of a fit with priors.
//!
//! With priors `A p ≈ v ± Σ_p` beside the data, the scaled posterior covariance is
//! `C = (H_d/s² + AᵀΣ_p⁻¹A)⁻¹` ([`super::Solved`]): the data's information over their reduced χ²,
//! the priors' as stated. Per term the result gives the σ of the data alone, `√(s² H_d⁻¹)_kk`, beside
//! the posterior σ; per prior its posterior `a·p`, σ's and the data's share `1 − aᵀCa/σ²` (for a
//! single prior on a term, the rank-one update: `σ_post² = C_d σ²/(C_d + σ²)`).
//!
//! **The conflict test.** At the posterior the priors' residuals `e = A p − v` have covariance
//! `R = Σ_p − A C Aᵀ` when prior and data agree (the residual of a least-squares
//! pseudo-observation: Tarantola, *Inverse Problem Theory*, 2005, §3.2; the same statistic is
//! `(A p_d − v)ᵀ(A C_d Aᵀ + Σ_p)⁻¹(A p_d − v)` of the data-only estimate, Box's prior-predictive
//! check, G. E. P. Box, *J. R. Statist. Soc. A* 143, 1980, 383–430). `eᵀR⁺e` is χ² with as many
//! degrees of freedom as directions the data bear on; the directions where the data's share is
//! below [`DATA_SHARE_MIN`] are left out (there the prior is the answer, and cannot be tested).

use super::Solved;
use crate::fit::core::problem::{FitProblem, PriorRow};
use crate::fit::core::uncertainty::Covariance;
use crate::fit::result::prior::{PriorEstimate, PriorTest};
use crate::fit::result::{FitResult, Flag, FlagKind};
use crate::numeric::chi2_sf;
use nalgebra::{DMatrix, DVector, SymmetricEigen};

/// The p-value of the conflict test below which a fit is flagged `prior_conflict`: 1 %, so that
/// one fit in a hundred with consistent priors is flagged.
pub const PRIOR_CONFLICT_P: f64 = 0.01;

/// Normalised prior residual beyond which a prior is named in the conflict flag: the two-sided
/// 1 % point of N(0, 1).
pub const PRIOR_CONFLICT_Z: f64 = 2.575_829_303_548_901;

/// The data's share of a direction below which the conflict test leaves it out: 0.1 %, where the
/// prior's residual is at most 3 % of its σ (`e ≈ share·(p_d − v)`) and its covariance the
/// difference of two nearly equal numbers.
pub const DATA_SHARE_MIN: f64 = 1e-3;

/// `wᵀ C w` over the parameters `cov` covers (a parameter it leaves out, at a bound, has no
/// variance).
fn quadratic(cov: &Covariance, weights: &[(usize, f64)], scaled: bool) -> f64 {
    let m = if scaled { &cov.scaled } else { &cov.crb };
    let at: Vec<(usize, f64)> = weights
        .iter()
        .filter_map(|&(j, w)| cov.index.iter().position(|&k| k == j).map(|x| (x, w)))
        .collect();
    let mut s = 0.0;
    for &(x, wx) in &at {
        for &(y, wy) in &at {
            s += wx * wy * m[(x, y)];
        }
    }
    s.max(0.0)
}

/// Fill the prior blocks of `r` (block `block` of the problem): `sigma_data` per term, the
/// `priors` list, the conflict test and its flag. Nothing without priors.
pub(super) fn fill_priors(
    r: &mut FitResult,
    problem: &FitProblem,
    p: &[f64],
    solved: &Solved,
    cov: &Covariance,
    block: usize,
    s2: f64,
) {
    if problem.priors.is_empty() {
        return;
    }
    let data = solved.data_member(block, s2);
    let data = data.filter(|d| !d.near_singular());
    for term in &problem.aero_terms {
        let (Some(i), Some(d)) = (term.param, data.as_ref()) else {
            continue;
        };
        let Some(c) = r.coefficients.iter_mut().find(|c| c.key == term.key.key()) else {
            continue;
        };
        c.sigma_data = d
            .index
            .iter()
            .position(|&k| k == i)
            .map(|x| d.scaled[(x, x)].max(0.0).sqrt());
    }
    r.priors = problem
        .priors
        .iter()
        .map(|q| estimate(q, p, cov, data.as_ref()))
        .collect();
    let test = conflict_test(&problem.priors, p, cov);
    if test.p_value < PRIOR_CONFLICT_P {
        r.flags.push(conflict_flag(&r.priors, &test));
    }
    if data.is_none() {
        r.flags.push(Flag {
            kind: FlagKind::NearSingular,
            message: "the data alone do not determine the model: the priors supply the directions they leave (no data-only σ is given)".into(),
        });
    }
    r.prior_test = Some(test);
}

/// One prior's block.
fn estimate(q: &PriorRow, p: &[f64], cov: &Covariance, data: Option<&Covariance>) -> PriorEstimate {
    let post_var = quadratic(cov, &q.weights, true);
    let sigma2 = q.sigma * q.sigma;
    let share = 1.0 - post_var / sigma2;
    let posterior = q.functional(p);
    let resid_var = sigma2 - post_var;
    PriorEstimate {
        name: q.label.clone(),
        source: q.source.clone(),
        value: q.value,
        sigma: q.sigma,
        posterior,
        sigma_posterior: Some(post_var.sqrt()),
        sigma_data: data.map(|d| quadratic(d, &q.weights, true).sqrt()),
        data_share: Some(share.clamp(0.0, 1.0)),
        z: (share >= DATA_SHARE_MIN).then(|| (posterior - q.value) / resid_var.sqrt()),
    }
}

/// The conflict test (module page): `eᵀR⁺e` in the priors' σ-scaled coordinates, whose
/// eigenvalues are the data's shares of the priors' directions.
fn conflict_test(priors: &[PriorRow], p: &[f64], cov: &Covariance) -> PriorTest {
    let m = priors.len();
    let e = DVector::from_iterator(
        m,
        priors.iter().map(|q| (q.functional(p) - q.value) / q.sigma),
    );
    // R_s = I − A_s C A_sᵀ with A_s = Σ_p^{-1/2} A.
    let r = DMatrix::from_fn(m, m, |i, j| {
        let mut acat = 0.0;
        for &(a, wa) in &priors[i].weights {
            let Some(x) = cov.index.iter().position(|&k| k == a) else {
                continue;
            };
            for &(b, wb) in &priors[j].weights {
                if let Some(y) = cov.index.iter().position(|&k| k == b) {
                    acat += wa * wb * cov.scaled[(x, y)];
                }
            }
        }
        let id = if i == j { 1.0 } else { 0.0 };
        id - acat / (priors[i].sigma * priors[j].sigma)
    });
    let eig = SymmetricEigen::new(r);
    let (mut chi2, mut dof) = (0.0, 0);
    for (k, &lambda) in eig.eigenvalues.iter().enumerate() {
        if lambda >= DATA_SHARE_MIN {
            let proj = eig.eigenvectors.column(k).dot(&e);
            chi2 += proj * proj / lambda;
            dof += 1;
        }
    }
    PriorTest {
        chi2,
        dof,
        p_value: if dof > 0 { chi2_sf(chi2, dof) } else { 1.0 },
        threshold: PRIOR_CONFLICT_P,
    }
}

/// The `prior_conflict` flag: the test and the priors whose residual is beyond
/// [`PRIOR_CONFLICT_Z`] (or the largest, when none alone is).
fn conflict_flag(priors: &[PriorEstimate], test: &PriorTest) -> Flag {
    let mut named: Vec<&PriorEstimate> = priors
        .iter()
        .filter(|q| q.z.is_some_and(|z| z.abs() > PRIOR_CONFLICT_Z))
        .collect();
    if named.is_empty() {
        named.extend(priors.iter().filter(|q| q.z.is_some()).max_by(|a, b| {
            a.z.unwrap_or(0.0)
                .abs()
                .total_cmp(&b.z.unwrap_or(0.0).abs())
        }));
    }
    let list = named
        .iter()
        .map(|q| {
            format!(
                "{} (prior {:.4} ± {:.4}, fit {:.4}, z {:+.1})",
                q.name,
                q.value,
                q.sigma,
                q.posterior,
                q.z.unwrap_or(f64::NAN)
            )
        })
        .collect::<Vec<_>>()
        .join("; ");
    Flag {
        kind: FlagKind::PriorConflict,
        message: format!(
            "the data disagree with the priors (χ² {:.1} on {} directions, p = {:.2e} < {}): {list}; check the prior's source, its σ and its flight condition",
            test.chi2, test.dof, test.p_value, test.threshold
        ),
    }
}
