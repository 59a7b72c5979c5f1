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
//! A table knot (`Cmqs@a10`, [`crate::physics::table`]) enters a functional through its table's
//! weights: the table at (α_t, M) is `Σ_k w_k(α_t, M) c_k`, exactly linear in the knots.
//!
//! Held terms and terms on a bound have no σ and add no variance. A free term missing from the
//! correlation matrix (an old file) is taken as uncorrelated with the others. Correlations are
//! looked up by term key, and by the short name (`Cma1`) as well for files that used it.

use crate::fit::config::TermKey;
use crate::fit::result::group::GroupFitResult;
use crate::fit::result::{CoefficientEstimate, Correlation};
use crate::fit::FitResult;
use crate::physics::table::TableGrid;
use crate::physics::Coefficient;
use nalgebra::DMatrix;
use std::sync::Arc;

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
    /// The grids of the tables whose knots are among the terms.
    pub tables: Vec<Arc<TableGrid>>,
}

/// A table's weights at one point: its grid and `w_k` by value index.
pub type TableWeights = Option<(Arc<TableGrid>, Vec<f64>)>;

/// α_t step of the slope of a table at 0° ([`FittedCoefficients::alpha_part`] of power 1), deg:
/// the one-sided difference of a spline is exact to O(δ²) ~ 1e-8 of the slope at 1e-4°.
const TABLE_SLOPE_STEP_DEG: f64 = 1e-4;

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
                key: c.term_key(),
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
            tables: vec![],
        }
    }

    /// The evaluator with the grids of its table knots (a result's `tables`).
    pub fn with_tables(mut self, grids: &[TableGrid]) -> Self {
        self.tables = grids.iter().map(|g| Arc::new(g.clone())).collect();
        self
    }

    /// The table of `which`, if the terms have one.
    pub fn table(&self, which: Coefficient) -> Option<&Arc<TableGrid>> {
        self.tables.iter().find(|g| g.coefficient == which)
    }

    /// The weights of `which`'s table at (α_t deg, Mach) by `f` of its grid (`None` without one).
    pub fn table_weights(
        &self,
        which: Coefficient,
        f: impl Fn(&TableGrid) -> Vec<f64>,
    ) -> TableWeights {
        self.table(which).map(|g| (g.clone(), f(g)))
    }

    /// The weight of knot `k` in `tw` (`None` when `k` is not a knot of that table).
    pub fn knot_weight(tw: &TableWeights, k: &TermKey) -> Option<f64> {
        let n = k.knot?;
        let (g, w) = tw.as_ref()?;
        (g.coefficient == k.coefficient)
            .then(|| g.knot_index(n.alpha_milli, n.mach_milli).map(|i| w[i]))
            .flatten()
    }

    /// The evaluator of a single-shot fit.
    pub fn of_fit(fit: &FitResult) -> Self {
        Self::new(fit.mach_ref, &fit.coefficients, &fit.correlation).with_tables(&fit.tables)
    }

    /// The evaluator of a group (multiple) fit's shared terms.
    pub fn of_group(group: &GroupFitResult) -> Self {
        let grids = group.members.first().map_or(&[][..], |m| &m.tables[..]);
        Self::new(group.mach_ref, &group.coefficients, &group.correlation).with_tables(grids)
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
        let tw = self.table_weights(which, |g| g.weights(alpha_t_rad.to_degrees(), mach));
        self.functional(|k| {
            if k.coefficient != which {
                return None;
            }
            match k.knot {
                None => Some(k.alpha_factor(alpha_t_rad) * monomial(dm, k.mach_power)),
                Some(_) => Self::knot_weight(&tw, k),
            }
        })
    }

    /// The weights of `which`'s table in its α_t-power-`a` part ([`FittedCoefficients::alpha_part`]):
    /// its value at 0° (power 0) or its slope there, per rad (power 1); `None` for higher powers
    /// or without a table.
    pub fn alpha_part_weights(
        &self,
        which: Coefficient,
        alpha_power: u32,
        mach: f64,
    ) -> TableWeights {
        match alpha_power {
            0 => self.table_weights(which, |g| g.weights(0.0, mach)),
            1 => self.table_weights(which, |g| {
                let (w0, w1) = (g.weights(0.0, mach), g.weights(TABLE_SLOPE_STEP_DEG, mach));
                let step_rad = TABLE_SLOPE_STEP_DEG.to_radians();
                w0.iter().zip(w1).map(|(a, b)| (b - a) / step_rad).collect()
            }),
            _ => None,
        }
    }

    /// The α_t-power-`a` part of `which` at Mach `mach`, `Σ_b c_(a,b) (M − M_ref)^b`, with its 1σ;
    /// `None` when the model has no such term.
    pub fn alpha_part(&self, which: Coefficient, alpha_power: u32, mach: f64) -> Option<Estimate> {
        let tw = self.alpha_part_weights(which, alpha_power, mach);
        let present = tw.is_some()
            || self.terms.iter().any(|t| {
                t.key.coefficient == which && t.key.is_power() && t.key.alpha_power == alpha_power
            });
        if !present {
            return None;
        }
        let dm = mach - self.mach_ref;
        Some(self.functional(|k| {
            if k.coefficient != which {
                return None;
            }
            match k.knot {
                None => (k.alpha_power == alpha_power).then(|| monomial(dm, k.mach_power)),
                Some(_) => Self::knot_weight(&tw, k),
            }
        }))
    }
}

/// `x^n` with `0^0 = 1` (the constant term at α_t = 0 or M = M_ref).
pub fn monomial(x: f64, n: u32) -> f64 {
    x.powi(n as i32)
}
