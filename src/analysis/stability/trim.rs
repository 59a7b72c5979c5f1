//! The oscillation about a trim: the energy method of the module page carried to a body that
//! oscillates about `α_eq ≠ 0` (a fragment trimmed at 120°), and to a model over the whole circle
//! (harmonic terms) about 0°.
//!
//! For a planar oscillation `α = α_eq + A sin φ` the damping does the work of the constant
//!
//! `C_mqs,eff(A, M) = ⟨C_mqs(α_t(α_eq + A sin φ), M) cos²φ⟩ / ⟨cos²φ⟩`, `⟨·⟩` over φ ∈ (−π/2, π/2),
//!
//! with `α_t` the angle reflected into [0°, 180°] (`α_t = |α|` below 0°, `360° − α` above 180°: a
//! scalar coefficient is even about both ends). About `α_eq = 0` this is the quarter-cycle average
//! of the module page (the midpoint nodes of the half cycle are those of the quarter, mirrored).
//!
//! The linear theory about the trim (seed notes §2, after Aslanov & Timbai 1997) keeps the form of
//! the theory about 0° with the derivatives taken at `α_eq`:
//!
//! `ξ(A, M) = C_D(α_eq) − C_Lα(α_eq) + (m D²/2I_y) C_mqs,eff(A, M)`,
//!
//! `C_D = C_A cos α + C_N sin α` and `C_L = C_N cos α − C_A sin α` (conventions.md §3), `C_Lα` the
//! slope of `C_L` at `α_eq`: the drag at the trim decelerates the body (the `−C_D` of `d/dt = V d/ds`)
//! and the lift's change with the perturbation turns the flight path (`α = θ − γ`). At `α_eq = 0`
//! these are `C_A0` and `C_Nα − C_A0`. The trim's steady lift (a swerve) and gravity are
//! neglected. The pitch frequency is that of `C_mα(α_eq)`, the slope of `C_m` at the trim.
//!
//! The trim is the zero of the fitted `C_m(α_t, M)` followed by Newton's method from the angle the
//! analysis is about, so it moves with Mach. It depends on the terms: by the implicit-function
//! theorem `∂α_eq/∂c_j = −(∂C_m/∂c_j)/C_mα(α_eq)`, and every quantity above is linear in the terms
//! at a fixed trim, so the total sensitivity of `ξ` is `w_j + (∂ξ/∂α_eq) ∂α_eq/∂c_j` (delta method;
//! the sampled limit-cycle answer draws through the same linearisation).

use super::{StabilityModel, PLANAR_QUADRATURE_POINTS, TABLE_DA_STEP_RAD};
use crate::analysis::coefficients::{monomial, Estimate, FittedCoefficients};
use crate::physics::Coefficient;
use std::f64::consts::PI;

/// Central-difference step of the slopes at the trim (`C_mα`, `C_Lα`, `∂ξ/∂α_eq`), rad: the
/// truncation error ~h²/6·f''' is ~1e-11 of a slope, rounding ~1e-16/h ~1e-11 likewise.
pub const TRIM_SLOPE_STEP_RAD: f64 = 1e-5;

/// Newton iterations that follow the trim from the angle the analysis is about: quadratic
/// convergence reaches rounding in 4–5 from a start within a few degrees.
pub const TRIM_NEWTON_ITERATIONS: usize = 12;

/// A Newton step below this ends the iteration as converged, rad (1e-12 rad: rounding of an angle
/// near 2 rad).
pub const TRIM_ROOT_TOL_RAD: f64 = 1e-12;

/// The trim followed in Mach may move at most this far from the angle asked about, rad (30°):
/// further, Newton's method has left for another root, and that Mach has no trim of the analysis.
pub const TRIM_FOLLOW_MAX_RAD: f64 = 30.0 * PI / 180.0;

/// `α` reflected into [0, π] and the sign a directional coefficient takes there (odd about 0 and
/// about π; a scalar one is even).
fn reflect(alpha_rad: f64) -> (f64, f64) {
    // The swing of an analysis stays within one reflection (|A| ≤ 90°, 0 ≤ α_eq < 180°).
    if (0.0..=PI).contains(&alpha_rad) {
        return (alpha_rad, 1.0);
    }
    if (-PI..0.0).contains(&alpha_rad) {
        return (-alpha_rad, -1.0);
    }
    let a = alpha_rad.rem_euclid(2.0 * PI);
    if a <= PI {
        (a, 1.0)
    } else {
        (2.0 * PI - a, -1.0)
    }
}

impl FittedCoefficients {
    /// The weights of `which` at `(α, M)` on the terms, in term order (0 for the terms of other
    /// coefficients): `which(α, M) = Σ_j w_j c_j`. `α` may lie outside [0, π]: it is reflected
    /// there, with the sign a directional coefficient takes.
    pub fn point_weights(&self, which: Coefficient, alpha_rad: f64, mach: f64) -> Vec<f64> {
        let (at, flip) = reflect(alpha_rad);
        let sign = if which.is_directional() { flip } else { 1.0 };
        let dm = mach - self.mach_ref;
        let tw = self.table_weights(which, |g| g.weights(at.to_degrees(), mach));
        self.weights(|k| {
            if k.coefficient != which {
                return None;
            }
            match k.knot {
                None => Some(k.alpha_factor(at) * monomial(dm, k.mach_power)),
                Some(_) => Self::knot_weight(&tw, k),
            }
        })
        .into_iter()
        .map(|w| sign * w.unwrap_or(0.0))
        .collect()
    }

    /// `Σ_j w_j c_j` for weights in term order.
    pub fn dot(&self, w: &[f64]) -> f64 {
        self.terms.iter().zip(w).map(|(t, w)| t.value * w).sum()
    }

    /// The delta-method 1σ `√(wᵀΣw)` of weights in term order (`None` when no term with a σ has
    /// a non-zero weight).
    pub fn sigma_of(&self, w: &[f64]) -> Option<f64> {
        self.combine(
            &w.iter()
                .map(|w| (*w != 0.0).then_some(*w))
                .collect::<Vec<_>>(),
        )
        .sigma
    }

    /// `C_m(α, M)` of the point estimate.
    pub fn cm_at(&self, alpha_rad: f64, mach: f64) -> f64 {
        self.dot(&self.point_weights(Coefficient::Cm, alpha_rad, mach))
    }

    /// `∂C_m/∂α` at `(α, M)` by central difference ([`TRIM_SLOPE_STEP_RAD`]).
    pub fn cm_slope_at(&self, alpha_rad: f64, mach: f64) -> f64 {
        let h = TRIM_SLOPE_STEP_RAD;
        (self.cm_at(alpha_rad + h, mach) - self.cm_at(alpha_rad - h, mach)) / (2.0 * h)
    }

    /// The zero of `C_m(·, M)` followed by Newton's method from `start_rad`, rad — `None` when it
    /// does not converge, leaves (0, π), moves further than [`TRIM_FOLLOW_MAX_RAD`] or is not
    /// statically stable there (`C_mα ≥ 0`).
    pub fn follow_trim(&self, start_rad: f64, mach: f64) -> Option<f64> {
        let mut a = start_rad;
        let mut converged = false;
        for _ in 0..TRIM_NEWTON_ITERATIONS {
            let step = self.cm_at(a, mach) / self.cm_slope_at(a, mach);
            if !step.is_finite() {
                return None;
            }
            a -= step;
            if step.abs() < TRIM_ROOT_TOL_RAD {
                converged = true;
                break;
            }
        }
        let stable = self.cm_slope_at(a, mach) < 0.0;
        let near = (a - start_rad).abs() <= TRIM_FOLLOW_MAX_RAD;
        (converged && stable && near && a > 0.0 && a < PI).then_some(a)
    }

    /// `∂α_eq/∂c_j` in term order, `−(∂C_m/∂c_j)/C_mα` (implicit-function theorem; zeros at 0°,
    /// where the trim is fixed by symmetry).
    pub fn trim_gradient(&self, trim_rad: f64, mach: f64) -> Vec<f64> {
        if trim_rad == 0.0 {
            return vec![0.0; self.terms.len()];
        }
        let slope = self.cm_slope_at(trim_rad, mach);
        self.point_weights(Coefficient::Cm, trim_rad, mach)
            .into_iter()
            .map(|w| -w / slope)
            .collect()
    }

    /// The statically stable trims of `C_m` in (0°, 180°) at `mach`, rad, ascending: sign changes
    /// from + to − on a [`TRIM_SCAN_STEP_DEG`] scan, refined by [`FittedCoefficients::follow_trim`]
    /// (zeros within [`TRIM_END_MARGIN_DEG`] of the ends are the ends' symmetry, not trims).
    pub fn stable_trims_rad(&self, mach: f64) -> Vec<f64> {
        let n = (180.0 / TRIM_SCAN_STEP_DEG).round() as usize;
        let at = |i: usize| (i as f64 * TRIM_SCAN_STEP_DEG).to_radians();
        let mut out: Vec<f64> = vec![];
        for i in 1..n - 1 {
            let (a, b) = (at(i), at(i + 1));
            if !(self.cm_at(a, mach) > 0.0 && self.cm_at(b, mach) <= 0.0) {
                continue;
            }
            if let Some(r) = self.follow_trim(0.5 * (a + b), mach) {
                let deg = r.to_degrees();
                let inside = deg > TRIM_END_MARGIN_DEG && deg < 180.0 - TRIM_END_MARGIN_DEG;
                if inside && out.last().is_none_or(|p| (r - p).abs() > 1e-9) {
                    out.push(r);
                }
            }
        }
        out
    }

    /// A quantity `Σ_j w_j(α_eq) c_j` at the trim with the σ of its total sensitivity, the trim
    /// moving with the terms: `w + (∂/∂α_eq Σ w c) ∂α_eq/∂c` (module page).
    pub fn at_trim(&self, trim_rad: f64, mach: f64, f: impl Fn(f64) -> Vec<f64>) -> Estimate {
        let (value, total) = self.total_at_trim(trim_rad, mach, f);
        Estimate {
            value,
            sigma: self.sigma_of(&total),
        }
    }

    /// The value of [`FittedCoefficients::at_trim`] and its total sensitivity to the terms, in
    /// term order (the weights the sampled answer draws through).
    pub fn total_at_trim(
        &self,
        trim_rad: f64,
        mach: f64,
        f: impl Fn(f64) -> Vec<f64>,
    ) -> (f64, Vec<f64>) {
        let w = f(trim_rad);
        let value = self.dot(&w);
        if trim_rad == 0.0 {
            return (value, w);
        }
        let h = TRIM_SLOPE_STEP_RAD;
        let d = (self.dot(&f(trim_rad + h)) - self.dot(&f(trim_rad - h))) / (2.0 * h);
        (
            value,
            axpby(1.0, &w, d, &self.trim_gradient(trim_rad, mach)),
        )
    }

    /// The trim, `C_mα` and `C_mqs` there, each with its delta-method 1σ (the trim's movement
    /// with the terms included).
    pub fn trim_quantities(&self, trim_rad: f64, mach: f64) -> TrimQuantities {
        let h = TRIM_SLOPE_STEP_RAD;
        let slope = |a: f64| {
            axpby(
                0.5 / h,
                &self.point_weights(Coefficient::Cm, a + h, mach),
                -0.5 / h,
                &self.point_weights(Coefficient::Cm, a - h, mach),
            )
        };
        TrimQuantities {
            alpha_eq: Estimate {
                value: trim_rad,
                sigma: self.sigma_of(&self.trim_gradient(trim_rad, mach)),
            },
            cm_alpha: self.at_trim(trim_rad, mach, slope),
            cmqs: self.at_trim(trim_rad, mach, |a| {
                self.point_weights(Coefficient::Cmqs, a, mach)
            }),
        }
    }
}

/// A trim and the model there ([`FittedCoefficients::trim_quantities`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrimQuantities {
    /// The trim `α_eq`, rad.
    pub alpha_eq: Estimate,
    /// The slope `C_mα(α_eq)`, 1/rad.
    pub cm_alpha: Estimate,
    /// The damping `C_mqs(α_eq)`.
    pub cmqs: Estimate,
}

/// The scan step and end margin of the trims, as the fit's `trim` block.
pub use crate::physics::trim::{TRIM_END_MARGIN_DEG, TRIM_SCAN_STEP_DEG};

/// `(sin φ, cos²φ)` at the midpoint nodes of the half cycle φ ∈ (−π/2, π/2), `2 ×`
/// [`PLANAR_QUADRATURE_POINTS`] of them (computed once).
fn half_cycle_phases() -> &'static [(f64, f64)] {
    static PHASES: std::sync::OnceLock<Vec<(f64, f64)>> = std::sync::OnceLock::new();
    PHASES.get_or_init(|| {
        let n = 2 * PLANAR_QUADRATURE_POINTS;
        (0..n)
            .map(|i| {
                let phi = -0.5 * PI + (i as f64 + 0.5) / n as f64 * PI;
                (phi.sin(), phi.cos().powi(2))
            })
            .collect()
    })
}

/// `a·u + b·v` elementwise.
fn axpby(a: f64, u: &[f64], b: f64, v: &[f64]) -> Vec<f64> {
    u.iter().zip(v).map(|(x, y)| a * x + b * y).collect()
}

impl StabilityModel {
    /// Whether the analysis is the general one of this page (about a trim, or a model with
    /// harmonic terms about 0°) rather than the closed forms about α_t = 0.
    pub fn is_about_trim(&self) -> bool {
        self.about_rad.is_some()
    }

    /// The trim `α_eq(M)`, rad: 0 for an analysis about 0°; otherwise the zero of `C_m` followed
    /// from the angle asked about ([`FittedCoefficients::follow_trim`]).
    pub fn trim_rad(&self, mach: f64) -> Option<f64> {
        let start = self.about_rad?;
        if start == 0.0 {
            return Some(0.0);
        }
        self.coefficients.follow_trim(start, mach)
    }

    fn cm_slope_value(&self, alpha_rad: f64, mach: f64) -> f64 {
        self.coefficients.cm_slope_at(alpha_rad, mach)
    }

    fn trim_gradient(&self, trim_rad: f64, mach: f64) -> Vec<f64> {
        self.coefficients.trim_gradient(trim_rad, mach)
    }

    /// The trim at `mach` with its delta-method 1σ, rad.
    pub fn trim_estimate(&self, mach: f64) -> Option<Estimate> {
        let a = self.trim_rad(mach)?;
        Some(Estimate {
            value: a,
            sigma: self.coefficients.sigma_of(&self.trim_gradient(a, mach)),
        })
    }

    /// Weights of the planar effective damping about `trim_rad` at amplitude `A` (module page):
    /// the midpoint rule on `2 ×` [`PLANAR_QUADRATURE_POINTS`] phases of the half cycle, term by
    /// term (only `C_mqs`'s terms carry weight; a table's knots by its weights at each phase).
    fn eff_weights_at(&self, trim_rad: f64, amplitude_rad: f64, mach: f64) -> Vec<f64> {
        let fc = &self.coefficients;
        let n = 2 * PLANAR_QUADRATURE_POINTS;
        // The reflected angle and cos²φ of each phase.
        let nodes: Vec<(f64, f64)> = half_cycle_phases()
            .iter()
            .map(|&(sin_phi, c2)| (reflect(trim_rad + amplitude_rad * sin_phi).0, c2))
            .collect();
        debug_assert_eq!(nodes.len(), n);
        let norm: f64 = nodes.iter().map(|q| q.1).sum();
        let dm = mach - fc.mach_ref;
        let mut out = vec![0.0; fc.terms.len()];
        let table = fc.table(Coefficient::Cmqs).cloned();
        let mut knots = table.as_ref().map(|g| vec![0.0; g.n_knots()]);
        if let (Some(g), Some(acc)) = (&table, knots.as_mut()) {
            for &(at, c2) in &nodes {
                for (o, w) in acc.iter_mut().zip(g.weights(at.to_degrees(), mach)) {
                    *o += w * c2;
                }
            }
        }
        let tw = table.zip(knots);
        for (o, t) in out.iter_mut().zip(&fc.terms) {
            let k = &t.key;
            if k.coefficient != Coefficient::Cmqs {
                continue;
            }
            *o = match k.knot {
                // A constant averages to itself.
                None if k.alpha_power == 0 => norm * monomial(dm, k.mach_power),
                None => {
                    nodes
                        .iter()
                        .map(|&(at, c2)| k.alpha_factor(at) * c2)
                        .sum::<f64>()
                        * monomial(dm, k.mach_power)
                }
                Some(_) => FittedCoefficients::knot_weight(&tw, k).unwrap_or(0.0),
            } / norm;
        }
        out
    }

    /// Weights of `C_D(α)` and `C_L(α)` (module page).
    fn drag_lift_weights(&self, alpha_rad: f64, mach: f64) -> (Vec<f64>, Vec<f64>) {
        let fc = &self.coefficients;
        let ca = fc.point_weights(Coefficient::CA, alpha_rad, mach);
        let cn = fc.point_weights(Coefficient::CN, alpha_rad, mach);
        let (s, c) = alpha_rad.sin_cos();
        (axpby(c, &ca, s, &cn), axpby(c, &cn, -s, &ca))
    }

    /// Weights of `C_D(α_eq)` and `C_Lα(α_eq)`.
    fn drag_lift_slope_weights(&self, trim_rad: f64, mach: f64) -> (Vec<f64>, Vec<f64>) {
        let h = TRIM_SLOPE_STEP_RAD;
        let (cd, _) = self.drag_lift_weights(trim_rad, mach);
        let (_, hi) = self.drag_lift_weights(trim_rad + h, mach);
        let (_, lo) = self.drag_lift_weights(trim_rad - h, mach);
        (cd, axpby(0.5 / h, &hi, -0.5 / h, &lo))
    }

    /// The weights of ξ at a fixed trim.
    fn xi_weights_at(&self, trim_rad: f64, amplitude_rad: f64, mach: f64) -> Vec<f64> {
        let (cd, cla) = self.drag_lift_slope_weights(trim_rad, mach);
        let eff = self.eff_weights_at(trim_rad, amplitude_rad, mach);
        let f = self.body.inertia_factor();
        axpby(1.0, &axpby(1.0, &cd, -1.0, &cla), f, &eff)
    }

    /// ξ and its total sensitivity to the terms (the trim moving with them), or `None` without a
    /// trim at `mach`.
    pub(super) fn xi_about(&self, amplitude_rad: f64, mach: f64) -> Option<(f64, Vec<f64>)> {
        let a = self.trim_rad(mach)?;
        Some(
            self.coefficients
                .total_at_trim(a, mach, |t| self.xi_weights_at(t, amplitude_rad, mach)),
        )
    }

    /// ξ alone at a fixed trim (for scans).
    pub(super) fn xi_about_value(&self, amplitude_rad: f64, mach: f64) -> f64 {
        self.trim_rad(mach).map_or(f64::NAN, |a| {
            self.coefficients
                .dot(&self.xi_weights_at(a, amplitude_rad, mach))
        })
    }

    /// `∂ξ/∂A` about the trim by central difference ([`TABLE_DA_STEP_RAD`]).
    pub(super) fn dxi_da_about(&self, amplitude_rad: f64, mach: f64) -> f64 {
        let h = TABLE_DA_STEP_RAD.min(amplitude_rad);
        (self.xi_about_value(amplitude_rad + h, mach)
            - self.xi_about_value(amplitude_rad - h, mach))
            / (2.0 * h)
    }

    /// A value at the trim of `mach` with the σ of its total sensitivity
    /// ([`FittedCoefficients::at_trim`]); NaN without a trim.
    fn about_estimate(&self, mach: f64, f: impl Fn(f64) -> Vec<f64>) -> Estimate {
        match self.trim_rad(mach) {
            Some(a) => self.coefficients.at_trim(a, mach, f),
            None => Estimate {
                value: f64::NAN,
                sigma: None,
            },
        }
    }

    /// Planar effective damping about the trim with its 1σ.
    pub(super) fn cmqs_planar_about(&self, amplitude_rad: f64, mach: f64) -> Estimate {
        self.about_estimate(mach, |a| self.eff_weights_at(a, amplitude_rad, mach))
    }

    /// The local damping at the swing's far end `α_eq + A` with its 1σ (the counterpart about a
    /// trim of the coning damping `C_mqs(A)` about 0°).
    pub(super) fn cmqs_local_about(&self, amplitude_rad: f64, mach: f64) -> Estimate {
        self.about_estimate(mach, |a| {
            self.coefficients
                .point_weights(Coefficient::Cmqs, a + amplitude_rad, mach)
        })
    }

    /// `C_D(α_eq)` with its 1σ.
    pub(super) fn drag_about(&self, mach: f64) -> Estimate {
        self.about_estimate(mach, |a| self.drag_lift_slope_weights(a, mach).0)
    }

    /// `C_Lα(α_eq)` with its 1σ, 1/rad.
    pub(super) fn lift_slope_about(&self, mach: f64) -> Estimate {
        self.about_estimate(mach, |a| self.drag_lift_slope_weights(a, mach).1)
    }

    /// `C_mα(α_eq)`, 1/rad (NaN without a trim at `mach`).
    pub(super) fn static_slope_about(&self, mach: f64) -> f64 {
        self.trim_rad(mach)
            .map_or(f64::NAN, |a| self.cm_slope_value(a, mach))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::coefficients::TermValue;
    use crate::analysis::stability::StabilityBody;
    use crate::fit::config::TermKey;
    use crate::physics::AlphaForm;
    use nalgebra::DMatrix;

    fn key(c: Coefficient, form: AlphaForm, k: u32) -> TermKey {
        TermKey {
            alpha_form: form,
            ..TermKey::power(c, k, 0)
        }
    }

    /// The fragment of the seed notes: `C_m = a sin α + a sin 2α` (trim at 120°), constant C_A,
    /// `C_N = n sin α`, `C_mqs = c0 + c2 cos 2α`.
    fn fragment(c2: f64) -> StabilityModel {
        let terms = [
            (key(Coefficient::CA, AlphaForm::Cos, 0), -0.2, 0.01),
            (key(Coefficient::CN, AlphaForm::Sin, 1), 0.6, 0.02),
            (key(Coefficient::Cm, AlphaForm::Sin, 1), 0.22, 0.004),
            (key(Coefficient::Cm, AlphaForm::Sin, 2), 0.22, 0.004),
            (key(Coefficient::Cmqs, AlphaForm::Cos, 0), -5.0, 0.2),
            (key(Coefficient::Cmqs, AlphaForm::Cos, 2), c2, 0.2),
        ];
        let n = terms.len();
        StabilityModel {
            coefficients: FittedCoefficients {
                mach_ref: 0.6,
                terms: terms
                    .iter()
                    .map(|(k, v, s)| TermValue {
                        key: *k,
                        value: *v,
                        sigma: Some(*s),
                    })
                    .collect(),
                covariance: DMatrix::from_fn(n, n, |i, j| {
                    if i == j {
                        terms[i].2 * terms[i].2
                    } else {
                        0.0
                    }
                }),
                tables: vec![],
            },
            body: StabilityBody {
                mass_kg: 2.0,
                diameter_m: 0.06,
                iyy_kg_m2: 0.0021,
            },
            density_kg_m3: 1.2,
            about_rad: Some(118f64.to_radians()),
        }
    }

    /// The trim of `a sin α + b sin 2α` is at `cos α = −a/(2b)` (Aslanov & Timbai 1997), its σ
    /// the implicit-function one: `∂α/∂a = −sin α/C_mα`, `∂α/∂b = −sin 2α/C_mα`,
    /// `C_mα = a cos α + 2b cos 2α`.
    #[test]
    fn the_trim_and_its_sigma_are_the_closed_form() {
        let m = fragment(0.0);
        let t = m.trim_estimate(0.6).unwrap();
        assert!((t.value - 120f64.to_radians()).abs() < 1e-10, "{}", t.value);
        let a = 120f64.to_radians();
        let slope = 0.22 * a.cos() + 0.44 * (2.0 * a).cos();
        let s = ((a.sin() / slope).powi(2) + ((2.0 * a).sin() / slope).powi(2)).sqrt() * 0.004;
        assert!(
            (t.sigma.unwrap() / s - 1.0).abs() < 1e-6,
            "{:?} vs {s}",
            t.sigma
        );
        assert!((m.static_slope_about(0.6) / slope - 1.0).abs() < 1e-8);
    }

    /// A constant damping is its own effective value at any amplitude; `C_mqs = c0 + c2 cos 2α`
    /// about 120° averages to `c0 + c2 cos 240° J0(2A)` (`⟨cos(2A sin φ) cos²φ⟩/⟨cos²φ⟩ =
    /// J₁(2A)/A` — checked against the quadrature of the local form instead of a Bessel table).
    #[test]
    fn effective_damping_about_the_trim() {
        let m = fragment(0.0);
        for a_deg in [2.0, 10.0, 40.0] {
            let e = m.cmqs_planar_about(f64::to_radians(a_deg), 0.6);
            assert!((e.value + 5.0).abs() < 1e-12, "{a_deg}: {}", e.value);
        }
        let m = fragment(1.5);
        let a = 15f64.to_radians();
        let eq = 120f64.to_radians();
        let n = 20000;
        let (mut s, mut w) = (0.0, 0.0);
        for i in 0..n {
            let phi = -0.5 * PI + (i as f64 + 0.5) / n as f64 * PI;
            let c2 = phi.cos().powi(2);
            s += (-5.0 + 1.5 * (2.0 * (eq + a * phi.sin())).cos()) * c2;
            w += c2;
        }
        let e = m.cmqs_planar_about(a, 0.6).value;
        assert!((e - s / w).abs() < 1e-6, "{e} vs {}", s / w);
    }

    /// ξ's drag and lift parts are those of conventions.md §3 at the trim; its σ includes the
    /// trim's own movement (non-zero even with the damping's σ alone removed).
    #[test]
    fn xi_about_the_trim() {
        let m = fragment(0.0);
        let eq = 120f64.to_radians();
        let (s, c) = eq.sin_cos();
        let cd = -0.2 * c + 0.6 * s * s;
        // C_L = C_N cos α − C_A sin α: dC_L/dα = 0.6 cos 2α + 0.2 cos α.
        let cla = 0.6 * (2.0 * eq).cos() + 0.2 * c;
        let xi_expected = cd - cla + m.body.inertia_factor() * -5.0;
        let (xi, w) = m.xi_about(10f64.to_radians(), 0.6).unwrap();
        assert!((xi - xi_expected).abs() < 1e-8, "{xi} vs {xi_expected}");
        // The Cm terms carry weight through the trim's movement.
        assert!(w[2] != 0.0 && w[3] != 0.0);
        // A constant damping: no limit cycle about the trim.
        assert!(m.limit_cycles(0.6).is_empty());
    }

    /// About 0° the general form is the closed form of the module page (a power model): the
    /// same ξ, σ and limit cycle to the quadrature's error (odd powers, ~4e-5 relative).
    #[test]
    fn about_zero_is_the_closed_form() {
        let mut m = fragment(0.0);
        let p = |c, k| TermKey::power(c, k, 0);
        for (t, k) in m.coefficients.terms.iter_mut().zip([
            p(Coefficient::CA, 0),
            p(Coefficient::CN, 1),
            p(Coefficient::Cm, 1),
            p(Coefficient::Cmqs, 1),
            p(Coefficient::Cmqs, 0),
            p(Coefficient::Cmqs, 2),
        ]) {
            t.key = k;
        }
        m.coefficients.terms[0].value = 1.2;
        m.coefficients.terms[2].value = -0.1;
        m.coefficients.terms[3].value = -3.0;
        m.coefficients.terms[4].value = 0.4;
        m.coefficients.terms[5].value = -10.0;
        let closed = StabilityModel {
            about_rad: None,
            ..m.clone()
        };
        m.about_rad = Some(0.0);
        for a_deg in [3.0, 12.0, 30.0] {
            let a = f64::to_radians(a_deg);
            let (g, c) = (m.xi(a, 1.0), closed.xi(a, 1.0));
            assert!(
                (g.value - c.value).abs() < 1e-4 * c.value.abs(),
                "{g:?} vs {c:?}"
            );
            assert!((g.sigma.unwrap() / c.sigma.unwrap() - 1.0).abs() < 1e-4);
        }
        let (g, c) = (m.limit_cycles(1.0), closed.limit_cycles(1.0));
        assert_eq!(g.len(), c.len());
        assert!(!c.is_empty());
        for (g, c) in g.iter().zip(&c) {
            assert!(
                (g.amplitude_rad / c.amplitude_rad - 1.0).abs() < 1e-4,
                "{g:?} vs {c:?}"
            );
            assert_eq!(g.stable, c.stable);
        }
    }

    /// A damping that changes sign away from the trim has its limit cycle where the planar
    /// average crosses `C_D − C_Lα` over the inertia factor.
    #[test]
    fn a_limit_cycle_about_the_trim() {
        // c0 + c2 cos 2α with c2 < 0 is least damped at α_eq (cos 240° < 0) … choose values for
        // which ξ changes sign within 60°.
        let mut m = fragment(0.0);
        m.coefficients.terms[4].value = 0.5;
        m.coefficients.terms[5].value = 6.0;
        let cycles = m.limit_cycles(0.6);
        assert!(!cycles.is_empty(), "no cycle");
        for c in &cycles {
            assert!(m.xi_about_value(c.amplitude_rad, 0.6).abs() < 1e-8);
            assert!(c.sigma_rad.is_some_and(|s| s > 0.0));
        }
    }
}
