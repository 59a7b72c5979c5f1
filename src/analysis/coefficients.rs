//! The one evaluator of fitted coefficients: `C(α_t, M)` and any linear functional of the terms,
//! each with its delta-method 1σ.
//!
//! A fit gives the terms `c_j` of every coefficient (conventions.md §3, `C = Σ c_j α_t^a_j
//! (M − M_ref)^b_j`), their 1σ `σ_j` and the correlation matrix `ρ_jk` of the free ones, keyed by
//! term key (`Cm.a1`). A linear functional `L = Σ_j w_j c_j` — a coefficient at one `(α_t, M)`
//! (`w_j = α_t^a_j (M − M_ref)^b_j`), a cycle-averaged damping, the dynamic-stability indicator —
//! has the first-order (delta-method) variance `Var L = wᵀ Σ w`, `Σ_jk = ρ_jk σ_j σ_k`, exact for a
//! linear functional of Gaussian estimates (e.g. Bevington & Robinson, *Data Reduction and Error
//! Analysis*, 3rd ed., 2003, §3.2, eq. 3.13).
//!
//! Held terms and terms on a bound have no σ and add no variance. A free term missing from the
//! correlation matrix (an old file) is taken as uncorrelated with the others. Correlations are
//! looked up by term key, and by the short name (`Cma1`) as well for files that used it.

use crate::fit::config::TermKey;
use crate::fit::result::group::GroupFitResult;
use crate::fit::result::{CoefficientEstimate, Correlation};
use crate::fit::FitResult;
use crate::physics::Coefficient;
use nalgebra::DMatrix;

/// A value with its 1σ (`None` when no term it depends on has a σ).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// The value.
    pub value: f64,
    /// Its delta-method 1σ.
    pub sigma: Option<f64>,
}

/// One term of a fit: key, value and 1σ.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TermValue {
    /// The term.
    pub key: TermKey,
    /// Its estimate (or held value).
    pub value: f64,
    /// Its 1σ; `None` when held or on a bound.
    pub sigma: Option<f64>,
}

/// The fitted terms of one fit with their covariance: the evaluator.
#[derive(Debug, Clone, PartialEq)]
pub struct FittedCoefficients {
    /// Reference Mach of the `(M − M_ref)` powers.
    pub mach_ref: f64,
    /// The terms, in the fit's order.
    pub terms: Vec<TermValue>,
    /// Covariance `Σ_jk = ρ_jk σ_j σ_k` of the terms (zero rows and columns for terms without σ).
    pub covariance: DMatrix<f64>,
}

impl FittedCoefficients {
    /// The evaluator of a fit's terms with its correlation matrix.
    pub fn new(
        mach_ref: f64,
        coefficients: &[CoefficientEstimate],
        correlation: &Correlation,
    ) -> Self {
        let terms: Vec<TermValue> = coefficients
            .iter()
            .map(|c| TermValue {
                key: TermKey {
                    coefficient: c.coefficient,
                    alpha_power: c.alpha_power,
                    mach_power: c.mach_power,
                },
                value: c.value,
                sigma: c.sigma.filter(|s| !c.fixed && s.is_finite()),
            })
            .collect();
        let index: Vec<Option<usize>> = coefficients
            .iter()
            .zip(&terms)
            .map(|(c, t)| {
                let key = t.key.key();
                correlation
                    .names
                    .iter()
                    .position(|n| *n == key)
                    .or_else(|| correlation.names.iter().position(|n| *n == c.name))
            })
            .collect();
        let rho = |j: usize, k: usize| -> f64 {
            if j == k {
                return 1.0;
            }
            match (index[j], index[k]) {
                (Some(a), Some(b)) => correlation
                    .matrix
                    .get(a)
                    .and_then(|r| r.get(b))
                    .copied()
                    .filter(|r| r.is_finite())
                    .unwrap_or(0.0),
                _ => 0.0,
            }
        };
        let n = terms.len();
        let covariance = DMatrix::from_fn(n, n, |j, k| match (terms[j].sigma, terms[k].sigma) {
            (Some(sj), Some(sk)) => rho(j, k) * sj * sk,
            _ => 0.0,
        });
        FittedCoefficients {
            mach_ref,
            terms,
            covariance,
        }
    }

    /// The evaluator of a single-shot fit.
    pub fn of_fit(fit: &FitResult) -> Self {
        Self::new(fit.mach_ref, &fit.coefficients, &fit.correlation)
    }

    /// The evaluator of a group (multiple) fit's shared terms.
    pub fn of_group(group: &GroupFitResult) -> Self {
        Self::new(group.mach_ref, &group.coefficients, &group.correlation)
    }

    /// The terms' values in order.
    pub fn values(&self) -> Vec<f64> {
        self.terms.iter().map(|t| t.value).collect()
    }

    /// Whether the model has any term of `which`.
    pub fn has(&self, which: Coefficient) -> bool {
        self.terms.iter().any(|t| t.key.coefficient == which)
    }

    /// The weights `w_j = f(key_j)` of a linear functional, in term order: `None` for a term the
    /// functional does not involve, `Some(w)` for one it does (possibly with weight 0 at this point).
    pub fn weights(&self, f: impl Fn(&TermKey) -> Option<f64>) -> Vec<Option<f64>> {
        self.terms.iter().map(|t| f(&t.key)).collect()
    }

    /// `Σ w_j c_j` with its delta-method 1σ `√(wᵀΣw)` for weights `w` in term order (see
    /// [`FittedCoefficients::weights`]); the σ is `None` when no involved term has a σ.
    pub fn combine(&self, w: &[Option<f64>]) -> Estimate {
        debug_assert_eq!(w.len(), self.terms.len());
        let wv: Vec<f64> = w.iter().map(|w| w.unwrap_or(0.0)).collect();
        let value = self.terms.iter().zip(&wv).map(|(t, w)| t.value * w).sum();
        let any = self
            .terms
            .iter()
            .zip(w)
            .any(|(t, w)| t.sigma.is_some() && w.is_some());
        let mut var = 0.0;
        for j in 0..wv.len() {
            if wv[j] == 0.0 {
                continue;
            }
            for k in 0..wv.len() {
                var += wv[j] * self.covariance[(j, k)] * wv[k];
            }
        }
        Estimate {
            value,
            sigma: any.then(|| var.max(0.0).sqrt()),
        }
    }

    /// The linear functional `Σ f(key_j) c_j` with its delta-method 1σ (`f` as in
    /// [`FittedCoefficients::weights`]).
    pub fn functional(&self, f: impl Fn(&TermKey) -> Option<f64>) -> Estimate {
        self.combine(&self.weights(f))
    }

    /// The value alone of [`FittedCoefficients::functional`], `Σ f(key_j) c_j` (the same sum in
    /// the same order, so the same bits), without the O(n²) σ: for root scans that evaluate a
    /// functional thousands of times and need its σ only at the root.
    pub fn functional_value(&self, f: impl Fn(&TermKey) -> Option<f64>) -> f64 {
        self.terms
            .iter()
            .map(|t| t.value * f(&t.key).unwrap_or(0.0))
            .sum()
    }

    /// `C(α_t, M) = Σ c_j α_t^a_j (M − M_ref)^b_j` over the terms of `which`, with its 1σ.
    pub fn evaluate(&self, which: Coefficient, alpha_t_rad: f64, mach: f64) -> Estimate {
        let dm = mach - self.mach_ref;
        self.functional(|k| {
            (k.coefficient == which)
                .then(|| monomial(alpha_t_rad, k.alpha_power) * monomial(dm, k.mach_power))
        })
    }

    /// The α_t-power-`a` part of `which` at Mach `mach`, `Σ_b c_(a,b) (M − M_ref)^b`, with its 1σ;
    /// `None` when the model has no such term.
    pub fn alpha_part(&self, which: Coefficient, alpha_power: u32, mach: f64) -> Option<Estimate> {
        let present = self
            .terms
            .iter()
            .any(|t| t.key.coefficient == which && t.key.alpha_power == alpha_power);
        if !present {
            return None;
        }
        let dm = mach - self.mach_ref;
        Some(self.functional(|k| {
            (k.coefficient == which && k.alpha_power == alpha_power)
                .then(|| monomial(dm, k.mach_power))
        }))
    }
}

/// `x^n` with `0^0 = 1` (the constant term at α_t = 0 or M = M_ref).
pub fn monomial(x: f64, n: u32) -> f64 {
    x.powi(n as i32)
}
