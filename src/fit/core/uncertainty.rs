//! Uncertainty of the estimates from the information matrix `JᵀWJ` of the weighted residuals.
//!
//! Covariance `(JᵀWJ)⁻¹` is the Cramér–Rao bound at the stated measurement σ's; scaled by the
//! reduced χ² `s² = χ²/(N − n)` it is the usual least-squares estimate (Bard, *Nonlinear Parameter
//! Estimation*, 1974, §7-5; Seber & Wild, *Nonlinear Regression*, 1989, §5.1). The inverse is taken
//! in the diagonally scaled (correlation) form by symmetric eigen-decomposition, so that a
//! near-singular direction is seen, named and left out (pseudo-inverse) instead of poisoning all σ's.

use nalgebra::{DMatrix, SymmetricEigen};

/// Smallest eigenvalue of the scaled information matrix, relative to the largest, treated as
/// non-zero. Below it the direction is undetermined by the data (1e-12 ≈ 1e4 × f64 precision on
/// a matrix of squares).
pub const SINGULAR_RATIO: f64 = 1e-12;

/// A covariance over a subset of the parameters.
#[derive(Debug, Clone)]
pub struct Covariance {
    /// Parameter indices (into the problem's parameter list) covered, in order.
    pub index: Vec<usize>,
    /// Covariance at the stated σ's (Cramér–Rao bound).
    pub crb: DMatrix<f64>,
    /// Covariance scaled by the reduced χ².
    pub scaled: DMatrix<f64>,
    /// Condition number of the scaled information matrix.
    pub condition: f64,
    /// Whether some direction is undetermined.
    pub singular: bool,
    /// The weakest direction: `(parameter index, component)` of the eigenvector of the smallest
    /// eigenvalue, largest components first.
    pub weakest: Vec<(usize, f64)>,
}

/// Condition number of the information matrix beyond which the σ's are dominated by one poorly
/// determined direction and the matrix is reported as near singular (the fit's flag, the plan's).
pub const CONDITION_LIMIT: f64 = 1e10;

/// Components of the weakest direction smaller than this are not named (they do not take part).
const WEAKEST_COMPONENT_MIN: f64 = 0.2;

impl Covariance {
    /// Whether the information matrix is singular or near it ([`CONDITION_LIMIT`]).
    pub fn near_singular(&self) -> bool {
        self.singular || self.condition > CONDITION_LIMIT
    }

    /// The weakest direction in words: up to three parameters (named by `name` from a parameter
    /// index) with their components, e.g. `Cmqs.a0 (+0.71), Cmqs.a2 (-0.70)`.
    pub fn weakest_direction(&self, name: impl Fn(usize) -> String) -> String {
        self.weakest
            .iter()
            .take(3)
            .filter(|w| w.1.abs() > WEAKEST_COMPONENT_MIN)
            .map(|w| format!("{} ({:+.2})", name(w.0), w.1))
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// Correlation matrix.
    pub fn correlation(&self) -> DMatrix<f64> {
        let n = self.index.len();
        DMatrix::from_fn(n, n, |i, j| {
            let d = (self.crb[(i, i)] * self.crb[(j, j)]).sqrt();
            if d > 0.0 {
                self.crb[(i, j)] / d
            } else {
                0.0
            }
        })
    }
}

/// The pseudo-inverse of a symmetric information matrix taken in its diagonally scaled
/// (correlation) form, the treatment of [`covariance`]: eigen-directions below [`SINGULAR_RATIO`]
/// of the largest are left out.
#[derive(Debug, Clone)]
pub struct ScaledInverse {
    /// The (pseudo-)inverse, unscaled.
    pub inv: DMatrix<f64>,
    /// Largest and smallest eigenvalue of the scaled matrix.
    pub eig_range: [f64; 2],
    /// Whether some direction was left out (or a diagonal entry is zero).
    pub singular: bool,
    /// Eigenvector of the smallest scaled eigenvalue, as `(local index, component)`, largest
    /// components first.
    pub weakest: Vec<(usize, f64)>,
}

impl ScaledInverse {
    /// Condition number of the scaled matrix (∞ when its smallest eigenvalue is not positive).
    pub fn condition(&self) -> f64 {
        let [emax, emin] = self.eig_range;
        if emin > 0.0 {
            emax / emin
        } else {
            f64::INFINITY
        }
    }
}

/// [`ScaledInverse`] of the symmetric matrix `sub`.
pub fn scaled_inverse(sub: &DMatrix<f64>) -> ScaledInverse {
    let n = sub.nrows();
    let d: Vec<f64> = (0..n).map(|i| sub[(i, i)].max(0.0).sqrt()).collect();
    let scaled_h = DMatrix::from_fn(n, n, |i, j| {
        if d[i] > 0.0 && d[j] > 0.0 {
            sub[(i, j)] / (d[i] * d[j])
        } else {
            0.0
        }
    });
    let eig = SymmetricEigen::new(scaled_h);
    let (mut emax, mut emin, mut imin) = (0.0f64, f64::INFINITY, 0);
    for (k, &e) in eig.eigenvalues.iter().enumerate() {
        emax = emax.max(e);
        if e < emin {
            emin = e;
            imin = k;
        }
    }
    let thresh = SINGULAR_RATIO * emax;
    let mut inv = DMatrix::zeros(n, n);
    for (k, &e) in eig.eigenvalues.iter().enumerate() {
        if e > thresh {
            let v = eig.eigenvectors.column(k);
            inv += (v * v.transpose()) / e;
        }
    }
    let inv = DMatrix::from_fn(n, n, |i, j| {
        if d[i] > 0.0 && d[j] > 0.0 {
            inv[(i, j)] / (d[i] * d[j])
        } else {
            0.0
        }
    });
    let mut weakest: Vec<(usize, f64)> = if n > 0 {
        eig.eigenvectors
            .column(imin)
            .iter()
            .copied()
            .enumerate()
            .collect()
    } else {
        vec![]
    };
    weakest.sort_by(|a, b| b.1.abs().total_cmp(&a.1.abs()));
    ScaledInverse {
        inv,
        eig_range: [emax, emin],
        singular: n > 0 && (emin <= thresh || d.contains(&0.0)),
        weakest,
    }
}

/// Covariance of the parameters `index` from the full information matrix `h` (= JᵀJ of the
/// σ-weighted residuals) with reduced χ² `s2`.
pub fn covariance(h: &DMatrix<f64>, index: &[usize], s2: f64) -> Covariance {
    let n = index.len();
    let sub = DMatrix::from_fn(n, n, |i, j| h[(index[i], index[j])]);
    let si = scaled_inverse(&sub);
    let condition = si.condition();
    let scaled = &si.inv * s2;
    Covariance {
        index: index.to_vec(),
        crb: si.inv,
        scaled,
        condition,
        singular: si.singular,
        weakest: si.weakest.into_iter().map(|(i, v)| (index[i], v)).collect(),
    }
}

/// Student-t 97.5 % quantiles for 1–30 degrees of freedom (Abramowitz & Stegun, Table 26.10).
const T975: [f64; 30] = [
    12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
    2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
    2.052, 2.048, 2.045, 2.042,
];

/// Two-sided 97.5 % quantile of Student's t with `dof` degrees of freedom: the table up to 30,
/// then the Cornish–Fisher expansion (A&S 26.7.5; error < 1e-4 beyond 30, limit 1.95996).
pub fn t_quantile_975(dof: usize) -> f64 {
    let z: f64 = 1.959_963_984_540_054;
    match dof {
        0 => f64::INFINITY,
        1..=30 => T975[dof - 1],
        _ => {
            let n = dof as f64;
            let z3 = z.powi(3);
            let z5 = z.powi(5);
            let z7 = z.powi(7);
            z + (z3 + z) / (4.0 * n)
                + (5.0 * z5 + 16.0 * z3 + 3.0 * z) / (96.0 * n * n)
                + (3.0 * z7 + 19.0 * z5 + 17.0 * z3 - 15.0 * z) / (384.0 * n.powi(3))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn t_quantiles() {
        // Tables: t(0.975; 5) = 2.571, 10 → 2.228, 30 → 2.042, 100 → 1.984.
        for (n, t) in [
            (5, 2.571),
            (10, 2.228),
            (30, 2.042),
            (40, 2.021),
            (60, 2.000),
            (120, 1.980),
        ] {
            assert!(
                (t_quantile_975(n) - t).abs() < 2e-3,
                "{n}: {}",
                t_quantile_975(n)
            );
        }
    }

    #[test]
    fn inverse_of_well_posed_matrix() {
        let h = DMatrix::from_row_slice(2, 2, &[4.0, 1.0, 1.0, 3.0]);
        let c = covariance(&h, &[0, 1], 1.0);
        let inv = h.try_inverse().unwrap();
        assert!((c.crb - inv).abs().max() < 1e-14);
        assert!(!c.singular);
    }

    #[test]
    fn singular_direction_is_named() {
        let h = DMatrix::from_row_slice(3, 3, &[1.0, 1.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 2.0]);
        let c = covariance(&h, &[0, 1, 2], 1.0);
        assert!(c.singular);
        let top: Vec<usize> = c.weakest.iter().take(2).map(|w| w.0).collect();
        assert!(top.contains(&0) && top.contains(&1));
    }
}
