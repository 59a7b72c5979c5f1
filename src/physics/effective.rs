//! The planar effective (cycle-averaged) pitch damping of the energy method: for `α = A sin φ`,
//!
//! `C_mqs,eff(A, M) = ∫₀^{π/2} C_mqs(A sin φ, M) cos²φ dφ / ∫₀^{π/2} cos²φ dφ`
//!
//! (Schoenenberger & Queen, RTO-MP-AVT-152, 2008; the derivation is on the page of the
//! stability analysis, `analysis::stability`). It is linear in the damping's terms; this module holds the
//! weights both the stability analysis and the fit's priors use.

/// Phases of the midpoint rule over a quarter cycle: the integrand is smooth but for a table's
/// kinks (a linear table's knots) and the `|sin φ|^k` of odd powers at φ = 0, where the midpoint
/// rule's error is O(h²): (π/2 / 256)² ≈ 4e-5 relative, below the printed digits of any damping
/// (an even power is integrated exactly: the rule reflects to an equispaced one over the period).
pub const QUADRATURE_POINTS: usize = 256;

/// The weight `w_k = ⟨|sin φ|^k cos²φ⟩ / ⟨cos²φ⟩` of the term `α_t^k` in the planar effective
/// damping: `w_k = (4/π) J_k`, `J_k = ∫₀^{π/2} sin^kφ cos²φ dφ`, `J_0 = π/4`, `J_1 = 1/3`,
/// `J_k = (k−1)/(k+2) J_{k−2}` (Gradshteyn & Ryzhik 2.511).
pub fn planar_weight(alpha_power: u32) -> f64 {
    let k = alpha_power;
    let mut j = if k.is_multiple_of(2) {
        std::f64::consts::FRAC_PI_4
    } else {
        1.0 / 3.0
    };
    let mut n = if k.is_multiple_of(2) { 0 } else { 1 };
    while n < k {
        n += 2;
        j *= f64::from(n - 1) / f64::from(n + 2);
    }
    4.0 / std::f64::consts::PI * j
}

/// The planar effective value of any local damping `c(α_t)` (rad) at amplitude `amplitude_rad`,
/// by the midpoint rule on [`QUADRATURE_POINTS`] phases.
pub fn planar_effective(amplitude_rad: f64, c: impl Fn(f64) -> f64) -> f64 {
    let n = QUADRATURE_POINTS;
    let (mut sum, mut norm) = (0.0, 0.0);
    for i in 0..n {
        let phi = (i as f64 + 0.5) / n as f64 * std::f64::consts::FRAC_PI_2;
        let c2 = phi.cos().powi(2);
        norm += c2;
        sum += c(amplitude_rad * phi.sin()) * c2;
    }
    sum / norm
}

/// The planar effective weights `W_k(A, M) = ⟨w_k(A|sin φ|, M) cos²φ⟩/⟨cos²φ⟩` of a table's knots,
/// `⟨·⟩` over a quarter cycle by the midpoint rule ([`QUADRATURE_POINTS`]).
pub fn planar_table_weights(
    grid: &crate::physics::table::TableGrid,
    amplitude_rad: f64,
    mach: f64,
) -> Vec<f64> {
    let n = QUADRATURE_POINTS;
    let mut out = vec![0.0; grid.n_knots()];
    let mut norm = 0.0;
    for i in 0..n {
        let phi = (i as f64 + 0.5) / n as f64 * std::f64::consts::FRAC_PI_2;
        let c2 = phi.cos().powi(2);
        norm += c2;
        let w = grid.weights((amplitude_rad * phi.sin()).to_degrees(), mach);
        for (o, wk) in out.iter_mut().zip(w) {
            *o += wk * c2;
        }
    }
    out.iter_mut().for_each(|o| *o /= norm);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The quadrature reproduces the closed-form power weights (even powers exactly).
    #[test]
    fn quadrature_matches_the_closed_form() {
        for k in 0..6u32 {
            let a = 0.3;
            let q = planar_effective(a, |x| x.powi(k as i32));
            let exact = planar_weight(k) * a.powi(k as i32);
            let tol = if k % 2 == 0 { 1e-14 } else { 4e-5 };
            assert!((q - exact).abs() <= tol * exact, "k {k}: {q} vs {exact}");
        }
    }
}
