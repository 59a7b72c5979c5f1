//! The normal equations of a linearisation, dense or block-arrowhead ([`crate::fit::core::schur`]),
//! as the solver's step and convergence tests see them.

use crate::fit::core::problem::{FitProblem, Linearisation};
use crate::fit::core::schur::Arrowhead;
use nalgebra::{DMatrix, DVector};

/// The normal equations `JᵀJ`, `Jᵀr` of a linearisation: dense, or block-arrowhead for a problem
/// of several blocks sharing terms (see [`Arrowhead`]).
#[derive(Debug, Clone)]
pub enum NormalEquations {
    /// Dense `JᵀJ` (n × n) and `Jᵀr`.
    Dense {
        /// `JᵀJ`.
        h: DMatrix<f64>,
        /// `Jᵀr`.
        g: Vec<f64>,
    },
    /// Block-arrowhead form.
    Arrow(Arrowhead),
}

impl NormalEquations {
    /// The arrowhead form when the problem has more than one block and the structure allows the
    /// exact elimination ([`Arrowhead::new`]), the dense form otherwise.
    pub fn new(problem: &FitProblem, lin: &Linearisation) -> Self {
        if problem.blocks.len() > 1 {
            if let Some(a) = Arrowhead::new(problem, lin) {
                return NormalEquations::Arrow(a);
            }
        }
        let (h, g) = lin.normal_equations(problem.n_params());
        NormalEquations::Dense { h, g }
    }

    /// The same `JᵀJ` with the gradient `Jᵀr` replaced by `g` (full parameter order): the
    /// geodesic acceleration solves the damped system again for another right-hand side.
    pub fn with_gradient(&self, g: &[f64]) -> Self {
        match self {
            NormalEquations::Dense { h, .. } => NormalEquations::Dense {
                h: h.clone(),
                g: g.to_vec(),
            },
            NormalEquations::Arrow(a) => {
                let mut a = a.clone();
                a.ga = DVector::from_iterator(a.shared.len(), a.shared.iter().map(|&i| g[i]));
                a.gb = a
                    .own
                    .iter()
                    .map(|own| DVector::from_iterator(own.len(), own.iter().map(|&i| g[i])))
                    .collect();
                NormalEquations::Arrow(a)
            }
        }
    }

    /// The diagonal of `JᵀJ` (the Marquardt scaling before its floor).
    pub fn diagonal(&self) -> Vec<f64> {
        match self {
            NormalEquations::Dense { h, .. } => h.diagonal().iter().copied().collect(),
            NormalEquations::Arrow(a) => a.diagonal(),
        }
    }

    /// χ² reduction predicted by the Gauss–Newton model for step `d`: `−(2gᵀd + dᵀHd)`.
    pub fn predicted_reduction(&self, d: &[f64]) -> f64 {
        match self {
            NormalEquations::Dense { h, g } => {
                let hd = h * DVector::from_column_slice(d);
                -(2.0 * d.iter().zip(g).map(|(a, b)| a * b).sum::<f64>()
                    + d.iter().zip(hd.iter()).map(|(a, b)| a * b).sum::<f64>())
            }
            NormalEquations::Arrow(a) => a.predicted_reduction(d),
        }
    }
}
