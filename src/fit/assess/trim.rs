//! The trims of a fit: every zero of the fitted `C_m(α_t)` in (0°, 180°) at the shot's mean Mach
//! number, with the slope `C_mα` and the damping `C_mqs` there and the reduced frequency of the
//! small oscillation about it.
//!
//! A trim `α_eq` solves `C_m(α_eq) = 0`; about a stable one (`C_mα(α_eq) < 0`) the small planar
//! oscillation has `ω² ≈ −q∞ S D C_mα(α_eq) / I_yy` (linear theory about the trim, the derivatives
//! taken there; seed notes §2, after Aslanov & Timbai 1997), and its reduced frequency is
//! `k = ωD/(2V)` (the `qD/2V` convention, the axis on which forced-oscillation damping is given).
//! A moment of α_t powers alone is a series about 0°: its zeros outside the α_t range the fitted
//! motion covers are not reported (harmonic and table moments hold over the whole circle, and
//! their zeros outside it are reported as `extrapolated`).
//! The σ's are the delta method's ([`super::stability`]: central differences over the terms of the
//! root refined by Newton's method from the nominal one, `σ² = ∇gᵀ C ∇g`).

use super::stability::{delta_sigma, gradients};
use crate::fit::core::problem::FitProblem;
use crate::fit::core::uncertainty::Covariance;
use crate::fit::result::{FitResult, Trim};
#[cfg(test)]
use crate::physics::AeroModel;
use crate::physics::Coefficient;

use crate::physics::trim::{cm_slope, refine};
pub use crate::physics::trim::{cm_zeros, TRIM_END_MARGIN_DEG, TRIM_SCAN_STEP_DEG};

/// The trims of block `b` of a solved problem at `p` (`r` with its stations filled): every zero
/// of `C_m` in (0°, 180°) at the stations' mean Mach number.
pub fn trims(
    problem: &FitProblem,
    p: &[f64],
    cov: &Covariance,
    b: usize,
    r: &FitResult,
) -> Vec<Trim> {
    if r.stations.is_empty() {
        return vec![];
    }
    let ctx = problem.blocks[b].ctx;
    let n = r.stations.len() as f64;
    let mach = r.stations.iter().map(|s| s.mach).sum::<f64>() / n;
    let speed = mach * ctx.speed_of_sound_m_s;
    let q_inf = 0.5 * ctx.density_kg_m3 * speed * speed;
    let iyy = ctx.inertia[1][1];
    let aero0 = problem.aero(p);
    let [lo_deg, hi_deg] = r.alpha_t_range_deg;
    let inside = |a_rad: f64| (lo_deg..=hi_deg).contains(&a_rad.to_degrees());
    // A moment of α_t powers alone is a series about 0°, not a model outside the fitted range:
    // its zeros there are not trims. Harmonics and tables hold over the whole circle.
    let whole_circle = aero0.table(Coefficient::Cm).is_some()
        || aero0
            .terms
            .iter()
            .any(|t| t.coefficient == Coefficient::Cm && !t.alpha_form.is_power());
    cm_zeros(&aero0, mach)
        .into_iter()
        .filter(|a| whole_circle || inside(*a))
        .map(|root0| {
            // [α_eq, C_mα, C_mqs, k] at terms q; the root followed from the nominal one.
            let quantities = |q: &[f64]| -> [f64; 4] {
                let aero = problem.aero(q);
                let a = refine(&aero, root0, mach);
                let slope = cm_slope(&aero, a, mach);
                let cmqs = aero.coefficient(Coefficient::Cmqs, a, mach);
                let w2 = -q_inf * ctx.area_m2 * ctx.diameter_m * slope / iyy;
                let k = w2.sqrt() * ctx.diameter_m / (2.0 * speed);
                [a, slope, cmqs, k]
            };
            let g0 = quantities(p);
            let grads = gradients(problem, p, cov, b, &quantities);
            let sigma = |j: usize| delta_sigma(&grads, cov, j);
            let alpha_eq_deg = g0[0].to_degrees();
            Trim {
                mach,
                alpha_eq_deg,
                sigma_deg: sigma(0).map(f64::to_degrees),
                cm_alpha: g0[1],
                cm_alpha_sigma: sigma(1),
                cmqs: g0[2],
                cmqs_sigma: sigma(2),
                reduced_frequency: g0[3].is_finite().then_some(g0[3]),
                stable: g0[1] < 0.0,
                extrapolated: !inside(g0[0]),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::{AlphaForm, Term};

    fn moment(a: f64, b: f64) -> AeroModel {
        let t = |k: u32, v: f64| Term {
            coefficient: Coefficient::Cm,
            alpha_form: AlphaForm::Sin,
            alpha_power: k,
            mach_power: 0,
            value: v,
        };
        AeroModel {
            mach_ref: 0.0,
            terms: vec![t(1, a), t(2, b)],
            tables: vec![],
            mach_limits: None,
        }
    }

    /// `a sin α + b sin 2α` trims at `cos α = −a/(2b)` with slope `−2b sin²α_eq`
    /// (Aslanov & Timbai 1997).
    #[test]
    fn two_harmonic_trim_is_where_the_closed_form_puts_it() {
        for (a, b) in [(0.22, 0.22), (-0.1, 0.3), (0.05, -0.2)] {
            let m = moment(a, b);
            let z = cm_zeros(&m, 0.0);
            let want = (-a / (2.0 * b)).acos();
            assert_eq!(z.len(), 1, "{a} {b}: {z:?}");
            assert!((z[0] - want).abs() < 1e-12, "{} vs {}", z[0], want);
            let s = cm_slope(&m, z[0], 0.0);
            let s_want = -2.0 * b * want.sin().powi(2);
            assert!((s - s_want).abs() < 1e-8 * s_want.abs(), "{s} vs {s_want}");
        }
        // |a| > 2|b|: no trim between the ends.
        assert!(cm_zeros(&moment(0.5, 0.1), 0.0).is_empty());
    }
}
