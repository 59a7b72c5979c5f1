//! The largest eigenpair of a symmetric operator by Lanczos: the condition and weakest direction
//! of a group's information matrix without forming it.

use nalgebra::{DMatrix, DVector};

/// Lanczos steps at most for an extreme eigenvalue (each costs one block matrix–vector product,
/// linear in the number of shots, and a re-orthogonalisation against the previous vectors).
const LANCZOS_STEPS_MAX: usize = 150;
/// Residual `‖Av − θv‖ / θ` at which the Ritz pair has converged: the eigenvalue error is then of
/// the order of its square over the relative gap, far below the three digits reported.
const LANCZOS_TOLERANCE: f64 = 1e-9;

/// Largest eigenvalue and its eigenvector of the symmetric positive semi-definite operator `op`
/// on `ℝⁿ`, by the Lanczos method with full re-orthogonalisation from a fixed, deterministic start
/// (Golub & Van Loan, *Matrix Computations*, 4th ed., 2013, §10.1 and §10.3.1).
pub(crate) fn largest_eigenpair(
    n: usize,
    op: impl Fn(&DVector<f64>) -> DVector<f64>,
) -> (f64, DVector<f64>) {
    let mut q = DVector::from_fn(n, |i, _| 1.0 + 0.5 * ((i as f64) * 1.7 + 0.3).sin());
    q /= q.norm();
    let mut basis: Vec<DVector<f64>> = vec![];
    let (mut alpha, mut beta): (Vec<f64>, Vec<f64>) = (vec![], vec![]);
    let mut best = (0.0, q.clone());
    for k in 0..LANCZOS_STEPS_MAX.min(n) {
        let mut w = op(&q);
        let a = q.dot(&w);
        basis.push(q.clone());
        alpha.push(a);
        // Full re-orthogonalisation (twice is enough: Giraud et al., Numer. Math. 101, 2005).
        for _ in 0..2 {
            for v in &basis {
                let c = v.dot(&w);
                w.axpy(-c, v, 1.0);
            }
        }
        let b = w.norm();
        let m = k + 1;
        let t = DMatrix::from_fn(m, m, |i, j| {
            if i == j {
                alpha[i]
            } else if i == j + 1 {
                beta[j]
            } else if j == i + 1 {
                beta[i]
            } else {
                0.0
            }
        });
        let eig = nalgebra::SymmetricEigen::new(t);
        let (imax, &theta) = eig
            .eigenvalues
            .iter()
            .enumerate()
            .max_by(|x, y| x.1.total_cmp(y.1))
            .unwrap_or((0, &0.0));
        let s = eig.eigenvectors.column(imax);
        let mut v = DVector::zeros(n);
        for (j, bj) in basis.iter().enumerate() {
            v.axpy(s[j], bj, 1.0);
        }
        best = (theta, v);
        // ‖A y − θ y‖ = |β_k s_k| for the Ritz vector y (G&VL 2013, eq. 10.1.9).
        let residual = (b * s[m - 1]).abs();
        if b <= f64::EPSILON * theta.abs() || residual <= LANCZOS_TOLERANCE * theta.abs() {
            break;
        }
        beta.push(b);
        q = w / b;
    }
    let norm = best.1.norm();
    if norm > 0.0 {
        best.1 /= norm;
    }
    best
}
