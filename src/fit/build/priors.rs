//! The configuration's priors as rows of a stage's problem ([`PriorRow`]): each prior's
//! functional of the free aerodynamic parameters.
//!
//! The model is linear in its terms (powers, harmonics, Mach powers and table knots alike: a
//! spline's value is linear in its knot values), so a functional's weights are read off the model
//! itself: `w_j = f(e_j) − f(0)`, `offset = f(0)` with the held terms in place, exact to rounding
//! and the same arithmetic as the simulation's coefficients.

use crate::fit::config::{Prior, PriorAt};
use crate::fit::core::problem::{FitProblem, PriorRow};
use crate::physics::Coefficient;

/// Phases of the midpoint rule of a planar effective damping over a quarter cycle,
/// `⟨C_mqs(A|sin φ|, M) cos²φ⟩/⟨cos²φ⟩` (the stability analysis's effective damping,
/// [`crate::physics::effective`]; its power terms have the closed form there, which this matches to
/// O(h²) ≈ 4e-5 relative, far below any prior's σ).
pub const EFFECTIVE_QUADRATURE_POINTS: usize = crate::physics::effective::QUADRATURE_POINTS;

/// The rows of `priors` in `problem` (its free terms and held values as built): a prior none of
/// whose weights reaches a free parameter (a term this stage holds) is left out.
pub fn prior_rows(priors: &[Prior], problem: &FitProblem) -> Vec<PriorRow> {
    let n = problem.n_params();
    let aero_params: Vec<usize> = problem.aero_terms.iter().filter_map(|a| a.param).collect();
    let mut out = vec![];
    for prior in priors {
        let f = |p: &[f64]| functional(problem, prior, p);
        let mut p = vec![0.0; n];
        let offset = f(&p);
        let mut weights = vec![];
        for &j in &aero_params {
            p[j] = 1.0;
            let w = f(&p) - offset;
            p[j] = 0.0;
            if w != 0.0 {
                weights.push((j, w));
            }
        }
        if weights.is_empty() {
            continue;
        }
        out.push(PriorRow {
            label: prior.label(),
            source: prior.source.clone(),
            weights,
            offset,
            value: prior.value,
            sigma: prior.sigma,
        });
    }
    out
}

/// The prior's functional of the model at parameters `p`.
fn functional(problem: &FitProblem, prior: &Prior, p: &[f64]) -> f64 {
    let aero = problem.aero(p);
    let mach_of = |m: Option<f64>| m.unwrap_or(problem.mach_ref);
    match prior.at {
        PriorAt::Term(k) => problem
            .aero_terms
            .iter()
            .find(|a| a.key == k)
            .map_or(0.0, |a| a.param.map_or(a.held, |i| p[i])),
        PriorAt::Point {
            coefficient,
            alpha_deg,
            mach,
        } => aero.coefficient(coefficient, alpha_deg.to_radians(), mach_of(mach)),
        PriorAt::Effective {
            amplitude_deg,
            mach,
        } => {
            let m = mach_of(mach);
            crate::physics::effective::planar_effective(amplitude_deg.to_radians(), |a| {
                aero.coefficient(Coefficient::Cmqs, a, m)
            })
        }
    }
}
