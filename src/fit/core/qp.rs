//! The bounded step of an LM iteration: a quadratic programme over the free parameters with their
//! bounds and linear constraints (clarabel; Goulart & Chen, arXiv:2405.12762, 2024), or Cholesky
//! when nothing bounds it.

use crate::fit::core::problem::{Constraints, Param};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use nalgebra::{DMatrix, DVector};

/// The bounded step `min ½dᵀSd + g_sᵀd` over the parameters `idx` subject to their bounds and
/// the linear constraints at `p`: Cholesky when nothing bounds the step, clarabel otherwise. The
/// shared block of a group's Schur step, and the dense step of [`crate::fit::core::solver`] (all
/// parameters).
pub(crate) fn bounded_step(
    params: &[Param],
    constraints: &Constraints,
    p: &[f64],
    idx: &[usize],
    s: &DMatrix<f64>,
    gs: &DVector<f64>,
) -> Option<DVector<f64>> {
    let na = idx.len();
    if na == 0 {
        return Some(DVector::zeros(0));
    }
    let free = idx
        .iter()
        .all(|&i| params[i].lower == f64::NEG_INFINITY && params[i].upper == f64::INFINITY)
        && constraints.is_empty();
    if free {
        if let Some(ch) = s.clone().cholesky() {
            return Some(-ch.solve(gs));
        }
    }
    let (mut pi, mut pj, mut pv) = (vec![], vec![], vec![]);
    for j in 0..na {
        for i in 0..=j {
            let v = s[(i, j)];
            if v != 0.0 {
                pi.push(i);
                pj.push(j);
                pv.push(v);
            }
        }
    }
    let pm = CscMatrix::new_from_triplets(na, na, pi, pj, pv);
    let (mut ai, mut aj, mut av, mut b) = (vec![], vec![], vec![], vec![]);
    let mut row = 0;
    for (k, &i) in idx.iter().enumerate() {
        let prm = &params[i];
        if prm.upper.is_finite() {
            ai.push(row);
            aj.push(k);
            av.push(1.0);
            b.push(prm.upper - p[i]);
            row += 1;
        }
        if prm.lower.is_finite() {
            ai.push(row);
            aj.push(k);
            av.push(-1.0);
            b.push(p[i] - prm.lower);
            row += 1;
        }
    }
    for (terms, le) in constraints {
        let mut lhs = 0.0;
        for &(i, w) in terms {
            // Every constrained parameter is shared (checked by Arrowhead::new).
            let k = idx.iter().position(|&j| j == i)?;
            ai.push(row);
            aj.push(k);
            av.push(w);
            lhs += w * p[i];
        }
        b.push(le - lhs);
        row += 1;
    }
    let am = CscMatrix::new_from_triplets(row, na, ai, aj, av);
    let cones = if row > 0 {
        vec![SupportedConeT::NonnegativeConeT(row)]
    } else {
        vec![]
    };
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .build()
        .ok()?;
    let q: Vec<f64> = gs.iter().copied().collect();
    let mut solver = DefaultSolver::new(&pm, &q, &am, &b, &cones, settings).ok()?;
    solver.solve();
    match solver.solution.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => {
            let d = DVector::from_column_slice(&solver.solution.x);
            d.iter().all(|v| v.is_finite()).then_some(d)
        }
        _ => None,
    }
}
