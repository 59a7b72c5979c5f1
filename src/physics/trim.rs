//! The zeros of a model's `C_m(α_t)` in (0°, 180°): the trims (the fit's `trim` block, the truth
//! file's, the stability analysis about a trim). A trim `α_eq` solves `C_m(α_eq) = 0`; it is
//! statically stable where `C_mα(α_eq) < 0` (seed notes §2, after Aslanov & Timbai 1997).

use super::{AeroModel, Coefficient};

/// Step of the scan for sign changes of `C_m`, deg: a quarter degree resolves trims of a moment
/// with harmonics up to K = 9 (a period of 40°) and the knots of any table (≥ 1° apart); two
/// roots closer than this (a tangent, neutral trim) may be missed.
pub const TRIM_SCAN_STEP_DEG: f64 = 0.25;

/// Roots within this of 0° or 180° are the ends, where a directional coefficient vanishes by
/// symmetry (a sine series or a table held at 0 there), not movable trims, deg.
pub const TRIM_END_MARGIN_DEG: f64 = 0.5;

/// Central-difference step of the slope `dC_m/dα_t`, rad: the truncation error of the second
/// order difference, ~h²/6·C_m''' ≈ 1e-11 of the slope, is below the σ's by many orders; rounding
/// (~1e-16/h) likewise.
const SLOPE_STEP_RAD: f64 = 1e-5;

/// Newton iterations that refine a root (from a bracket found by the scan, or from the nominal
/// root for the delta method's perturbed terms): quadratic convergence reaches rounding in 4–5.
const NEWTON_ITERATIONS: usize = 8;

/// `C_m` at (α_t, M).
pub fn cm(aero: &AeroModel, alpha_rad: f64, mach: f64) -> f64 {
    aero.coefficient(Coefficient::Cm, alpha_rad, mach)
}

/// `dC_m/dα_t` at (α_t, M) by central difference ([`SLOPE_STEP_RAD`]).
pub fn cm_slope(aero: &AeroModel, alpha_rad: f64, mach: f64) -> f64 {
    let h = SLOPE_STEP_RAD;
    (cm(aero, alpha_rad + h, mach) - cm(aero, alpha_rad - h, mach)) / (2.0 * h)
}

/// The root of `C_m` refined by Newton's method from `alpha_rad` (unchanged where the slope
/// vanishes).
pub fn refine(aero: &AeroModel, mut alpha_rad: f64, mach: f64) -> f64 {
    for _ in 0..NEWTON_ITERATIONS {
        let s = cm_slope(aero, alpha_rad, mach);
        if s == 0.0 || !s.is_finite() {
            break;
        }
        let step = cm(aero, alpha_rad, mach) / s;
        if !step.is_finite() {
            break;
        }
        alpha_rad -= step;
    }
    alpha_rad
}

/// The zeros of `C_m(α_t)` at Mach `mach` in (0°, 180°), ascending, rad: sign changes over a
/// [`TRIM_SCAN_STEP_DEG`] scan, each bracket bisected then refined ([`refine`]).
pub fn cm_zeros(aero: &AeroModel, mach: f64) -> Vec<f64> {
    let n = (180.0 / TRIM_SCAN_STEP_DEG).round() as usize;
    let at = |i: usize| (i as f64 * TRIM_SCAN_STEP_DEG).to_radians();
    let mut out = vec![];
    let mut prev = cm(aero, at(1), mach);
    for i in 1..n - 1 {
        let (a, b) = (at(i), at(i + 1));
        let next = cm(aero, b, mach);
        if prev.is_finite() && next.is_finite() && (prev == 0.0 || prev * next < 0.0) {
            let (mut lo, mut hi, mut flo) = (a, b, prev);
            for _ in 0..40 {
                let mid = 0.5 * (lo + hi);
                let fm = cm(aero, mid, mach);
                if (fm < 0.0) == (flo < 0.0) && fm != 0.0 {
                    lo = mid;
                    flo = fm;
                } else {
                    hi = mid;
                }
            }
            let root = refine(aero, 0.5 * (lo + hi), mach);
            let deg = root.to_degrees();
            let inside = deg > TRIM_END_MARGIN_DEG && deg < 180.0 - TRIM_END_MARGIN_DEG;
            if inside && out.last().is_none_or(|r: &f64| (root - r).abs() > 1e-9) {
                out.push(root);
            }
        }
        prev = next;
    }
    out
}
