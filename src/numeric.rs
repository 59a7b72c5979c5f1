//! Small numerical helpers used by more than one stage of the pipeline (below `input`, so that
//! every stage may use them): least-squares polynomials and the SVD solve under them.

use nalgebra::{DMatrix, DVector};

/// Singular values below this fraction of the largest are treated as zero in the least-squares
/// solve (a rank-deficient design, e.g. repeated times, gives the minimum-norm solution rather
/// than a blow-up).
const POLYFIT_RCOND: f64 = 1e-12;

/// Least-squares polynomial of degree `deg` through `(t, y)`, coefficients low to high; `None`
/// with fewer than `deg + 1` points or when the SVD solve fails.
///
/// The design matrix is the Vandermonde matrix of `t / max|t|` (scaled for conditioning), solved
/// by SVD (Golub & Van Loan, *Matrix Computations*, 4th ed., §5.5); the coefficients are scaled
/// back to `t`.
pub fn polyfit(t: &[f64], y: &[f64], deg: usize) -> Option<Vec<f64>> {
    let n = t.len();
    let k = deg + 1;
    if n < k || y.len() != n {
        return None;
    }
    let ts = t.iter().fold(0.0f64, |a, &b| a.max(b.abs())).max(1e-300);
    let a = DMatrix::from_fn(n, k, |i, j| (t[i] / ts).powi(j as i32));
    let b = DVector::from_column_slice(y);
    let x = lstsq(a, &b, POLYFIT_RCOND)?;
    Some((0..k).map(|j| x[j] / ts.powi(j as i32)).collect())
}

/// Least-squares solution of `a x ≈ b` by SVD with singular values below `rcond` of the largest
/// treated as zero; `None` when the system holds a non-finite value (nalgebra's SVD iterates
/// without end on NaN: a start whose modes overflowed must fail, not hang) or the solve fails.
pub fn lstsq(a: DMatrix<f64>, b: &DVector<f64>, rcond: f64) -> Option<DVector<f64>> {
    if !a.iter().chain(b.iter()).all(|v| v.is_finite()) {
        return None;
    }
    a.svd(true, true).solve(b, rcond).ok()
}

/// The polynomial `c[0] + c[1]·t + c[2]·t² + …` at `t` (Horner's rule), in [`polyfit`]'s order.
pub fn polyval(c: &[f64], t: f64) -> f64 {
    c.iter().rev().fold(0.0, |acc, &v| acc * t + v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_a_cubic() {
        let t: Vec<f64> = (0..9).map(|i| 0.01 * i as f64).collect();
        let y: Vec<f64> = t
            .iter()
            .map(|&t| 2.0 - 3.0 * t + 0.5 * t * t + 7.0 * t * t * t)
            .collect();
        let c = polyfit(&t, &y, 3).unwrap();
        // Exact data: the fit is exact to rounding (the scaled Vandermonde system is well
        // conditioned for 9 points of degree 3).
        const TOL: f64 = 1e-9;
        for (got, want) in c.iter().zip([2.0, -3.0, 0.5, 7.0]) {
            assert!((got - want).abs() < TOL, "{got} vs {want}");
        }
        assert!(polyfit(&t[..3], &y[..3], 3).is_none());
    }
}
