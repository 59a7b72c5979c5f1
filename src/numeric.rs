//! Small numerical helpers used by more than one stage of the pipeline (below `input`, so that
//! every stage may use them): least-squares polynomials and the SVD solve under them, and the χ²
//! distribution's upper tail (the whiteness and prior-conflict tests).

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

/// ln Γ(x) for x > 0 (Lanczos, g = 7, n = 9; relative error < 1e-13: Press et al., *Numerical
/// Recipes*, 3rd ed., §6.1).
fn ln_gamma(x: f64) -> f64 {
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = C[0];
    let t = x + 7.5;
    for (i, c) in C.iter().enumerate().skip(1) {
        a += c / (x + i as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// Regularised upper incomplete gamma `Q(a, x)`: series for `x < a + 1`, else Lentz's continued
/// fraction (Numerical Recipes, 3rd ed., §6.2). Relative accuracy 1e-14.
pub fn gamma_q(a: f64, x: f64) -> f64 {
    const EPS: f64 = 1e-15;
    const TINY: f64 = 1e-300;
    if x <= 0.0 {
        return 1.0;
    }
    let gln = ln_gamma(a);
    if x < a + 1.0 {
        let (mut ap, mut sum, mut del) = (a, 1.0 / a, 1.0 / a);
        for _ in 0..1000 {
            ap += 1.0;
            del *= x / ap;
            sum += del;
            if del.abs() < sum.abs() * EPS {
                break;
            }
        }
        1.0 - sum * (-x + a * x.ln() - gln).exp()
    } else {
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / TINY;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..1000 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < TINY {
                d = TINY;
            }
            c = b + an / c;
            if c.abs() < TINY {
                c = TINY;
            }
            d = 1.0 / d;
            let del = d * c;
            h *= del;
            if (del - 1.0).abs() < EPS {
                break;
            }
        }
        (-x + a * x.ln() - gln).exp() * h
    }
}

/// Upper tail of χ²(k): `P(χ² ≥ x)`.
pub fn chi2_sf(x: f64, k: usize) -> f64 {
    gamma_q(k as f64 / 2.0, x / 2.0)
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
