//! The stability block of a fit result: linear-theory factors at the shot's mean Mach number
//! (formulas in [`crate::physics::linear_theory`]) with delta-method σ's from the covariance.
//!
//! Delta method (e.g. Bard, *Nonlinear Parameter Estimation*, 1974, §7-4): for a derived quantity
//! `g(p)`, `σ_g² = ∇gᵀ C ∇g` with `C` the scaled covariance of the free, non-bound parameters; the
//! gradient is taken by central differences of step [`DELTA_STEP_SIGMAS`]·σ_i per parameter.

use crate::fit::core::problem::{FitProblem, ParamKind};
use crate::fit::core::uncertainty::Covariance;
use crate::fit::result::{FitResult, Stability, ValueSigma};
use crate::fit::start::GYROSCOPIC_PHASE_MIN_RAD;
use crate::physics::linear_theory::{
    mccoy_terms, modes, planar, stability_condition_met, LinearCoefficients, LinearFlight,
};
use crate::physics::Coefficient;

/// Central-difference step of the delta method, in units of each parameter's σ: small enough
/// that the quantities are linear over it (they are smooth rational functions of the terms),
/// large enough to stay clear of rounding.
pub const DELTA_STEP_SIGMAS: f64 = 1e-3;

/// Index of the body roll rate p in the state vector (`physics::eom`).
const STATE_P: usize = 10;
/// Index of p among the 12 state parameters (`fit::config::STATE_NAMES`).
const PARAM_P: usize = 9;

/// Linear slopes of the model at parameters `p` and Mach `mach`: `C_A` at zero yaw and the
/// first-power α_t terms of `C_N`, `C_m`, `C_np`, the zero-power term of `C_mqs`.
fn slopes(problem: &FitProblem, p: &[f64], mach: f64) -> LinearCoefficients {
    let aero = problem.aero(p);
    let mut c = LinearCoefficients {
        ca: 0.0,
        cna: 0.0,
        cma: 0.0,
        cmqs: 0.0,
        cnpa: 0.0,
    };
    let dm = mach - aero.mach_ref;
    for t in &aero.terms {
        let v = t.value * dm.powi(t.mach_power as i32);
        // The value at α_t = 0 of a scalar coefficient, the slope there of a directional one:
        // a power term's a0 / a1, and every harmonic's cos 0 = 1, d(sin Kα)/dα = K.
        let at0 = v * t.alpha_form.value(t.alpha_power, 0.0);
        let slope0 = v * t.alpha_form.slope(t.alpha_power, 0.0);
        match t.coefficient {
            Coefficient::CA => c.ca += at0,
            Coefficient::CN => c.cna += slope0,
            Coefficient::Cm => c.cma += slope0,
            Coefficient::Cmqs => c.cmqs += at0,
            Coefficient::Cnp => c.cnpa += slope0,
            _ => {}
        }
    }
    c
}

/// Build the block for block `b` of a solved problem at `p`; `r` has its stations filled.
pub fn stability_block(
    problem: &FitProblem,
    p: &[f64],
    cov: &Covariance,
    b: usize,
    r: &FitResult,
) -> Option<Stability> {
    if r.stations.is_empty() {
        return None;
    }
    let blk = &problem.blocks[b];
    let ctx = blk.ctx;
    let n = r.stations.len() as f64;
    let mach = r.stations.iter().map(|s| s.mach).sum::<f64>() / n;
    let speed = mach * ctx.speed_of_sound_m_s;
    let (states, _) = problem.simulate_block(b, p).ok()?;
    let spin_mean = states.iter().map(|y| y[STATE_P]).sum::<f64>() / states.len() as f64;
    let p0_hat = problem.state_params(b, p)[PARAM_P];
    let span = r
        .stations
        .iter()
        .map(|s| s.x_model_m)
        .fold(f64::NEG_INFINITY, f64::max)
        - r.stations
            .iter()
            .map(|s| s.x_model_m)
            .fold(f64::INFINITY, f64::min);
    // The quantities at parameters q: the spin scales with the fitted initial spin.
    let quantities = |q: &[f64]| -> [f64; 9] {
        let c = slopes(problem, q, mach);
        let p0 = problem.state_params(b, q)[PARAM_P];
        let spin = if p0_hat != 0.0 {
            spin_mean * p0 / p0_hat
        } else {
            spin_mean
        };
        let f = LinearFlight::of(&ctx, speed, spin);
        let t = mccoy_terms(&c, &f);
        let m = modes(&t);
        let pl = planar(&t);
        [
            m.gyroscopic_sg,
            m.dynamic_sd,
            m.fast.frequency_rad_m,
            m.slow.frequency_rad_m,
            m.fast.damping_per_m,
            m.slow.damping_per_m,
            pl.damping_per_m,
            pl.frequency_rad_m,
            t.p_per_m,
        ]
    };
    let g0 = quantities(p);
    let grads = gradients(problem, p, cov, b, &quantities);
    let sigma = |j: usize| delta_sigma(&grads, cov, j);
    let vs = |j: usize| {
        g0[j].is_finite().then(|| ValueSigma {
            value: g0[j],
            sigma: sigma(j),
        })
    };
    let per_cal = |j: usize| {
        vs(j).map(|v| ValueSigma {
            value: v.value * ctx.diameter_m,
            sigma: v.sigma.map(|s| s * ctx.diameter_m),
        })
    };
    let spinning = g0[8].abs() * span.max(0.0) >= GYROSCOPIC_PHASE_MIN_RAD;
    let mut s = Stability {
        mach,
        speed_m_s: speed,
        spin_rad_s: spin_mean,
        spinning,
        ..Default::default()
    };
    if spinning {
        s.gyroscopic_sg = vs(0);
        s.dynamic_sd = vs(1);
        s.fast_frequency_rad_m = vs(2);
        s.slow_frequency_rad_m = vs(3);
        s.fast_damping_per_m = vs(4);
        s.slow_damping_per_m = vs(5);
        s.fast_damping_per_calibre = per_cal(4);
        s.slow_damping_per_calibre = per_cal(5);
        let met = stability_condition_met(g0[0], g0[1]);
        s.condition_met = Some(met);
        s.message = format!(
            "spinning: S_g = {:.3}, S_d = {:.3}; 1/S_g < S_d(2 − S_d) {}",
            g0[0],
            g0[1],
            if met {
                "is met (both arms damp)"
            } else {
                "is NOT met (an arm grows)"
            }
        );
    } else {
        s.planar_damping_per_m = vs(6);
        s.planar_damping_per_calibre = per_cal(6);
        s.planar_frequency_rad_m = vs(7);
        s.message = format!(
            "not spinning (gyroscopic phase |P|·L = {:.2} rad): planar damping {:.3e} /m",
            g0[8].abs() * span.max(0.0),
            g0[6]
        );
    }
    Some(s)
}

/// Central differences of the quantities over the parameters they depend on (the aero terms and
/// block `b`'s initial spin), each at ±[`DELTA_STEP_SIGMAS`] of its σ: `(covariance index,
/// gradient)` per parameter.
pub(crate) fn gradients<const N: usize>(
    problem: &FitProblem,
    p: &[f64],
    cov: &Covariance,
    b: usize,
    quantities: &dyn Fn(&[f64]) -> [f64; N],
) -> Vec<(usize, [f64; N])> {
    let mut grads: Vec<(usize, [f64; N])> = vec![];
    for (k, &i) in cov.index.iter().enumerate() {
        let relevant = match problem.params[i].kind {
            ParamKind::Aero(_) => true,
            ParamKind::State { block, index } => block == b && index == PARAM_P,
        };
        if !relevant {
            continue;
        }
        let sd = cov.scaled[(k, k)].max(0.0).sqrt();
        let h = DELTA_STEP_SIGMAS
            * if sd > 0.0 {
                sd
            } else {
                1e-6 * (1.0 + p[i].abs())
            };
        let mut qp = p.to_vec();
        let mut qm = p.to_vec();
        qp[i] += h;
        qm[i] -= h;
        let (gp, gm) = (quantities(&qp), quantities(&qm));
        let mut d = [0.0; N];
        for j in 0..N {
            d[j] = (gp[j] - gm[j]) / (2.0 * h);
        }
        grads.push((k, d));
    }
    grads
}

/// The delta-method σ of quantity `j`, `√(gᵀ C g)` (`None` without a gradient or when not a
/// finite variance).
pub(crate) fn delta_sigma<const N: usize>(
    grads: &[(usize, [f64; N])],
    cov: &Covariance,
    j: usize,
) -> Option<f64> {
    if grads.is_empty() {
        return None;
    }
    let mut v = 0.0;
    for (ka, da) in grads {
        for (kb, db) in grads {
            v += da[j] * cov.scaled[(*ka, *kb)] * db[j];
        }
    }
    (v.is_finite() && v >= 0.0).then(|| v.sqrt())
}
