//! Property test of the fit problem's Jacobian: the dual-number Jacobian of
//! [`FitProblem::linearise`] (with `jacobian_tolerance = None`, i.e. the derivative of the very
//! discretisation the residuals use) against central finite differences of the residuals.
//!
//! The oracle must difference the *same* discretisation: re-simulating at a perturbed point would
//! let the adaptive integrator choose different steps, and the step change (a discontinuity of
//! size ~tolerance) would swamp the difference quotient. So the finite differences replay the base
//! point's step record ([`FitProblem::simulate_block`]) in f64 with [`replay`], and the residuals
//! are recomputed here from the replayed states (independently of the library's residual code),
//! with [`state_from_params`], [`outputs`] and [`wrap_pi`].
//!
//! Points: a reference fit of REF-CAP-01 (eight free terms + ten initial-state parameters), each
//! parameter perturbed by a random fraction of a per-kind scale.

mod common;
use common::root as manifest;

use proptest::prelude::*;
use rangefit::fit::build::{ProblemSpec, Stage};
use rangefit::fit::core::problem::{outputs, state_from_params, FitProblem, ParamKind};
use rangefit::fit::{fit_shot, FitConfig};
use rangefit::input::{load_shot, Channel};
use rangefit::physics::frames::wrap_pi;
use rangefit::physics::FlightContext;
use rangefit::simulate::{replay, StepRecord};
use std::collections::BTreeSet;
use std::sync::OnceLock;

/// Cases: each is one 6-DoF simulation, three 8-wide dual replays and 72 f64 replays.
const CASES: u32 = 16;

/// Step of the finite differences, as a fraction of the parameter's perturbation scale (itself
/// ~3 % of a term, a few mm, 0.3°…). The residuals replayed over ~10³ steps carry rounding noise
/// that is not smooth in `p` (~1e-9 in units of σ), so small steps amplify it: on the reference
/// point the two-point quotient is worst at 4e-7 (h = 1e-3) and 5e-5 (h = 1e-5). A larger step
/// with the fourth-order stencil `(8(r₊ − r₋) − (r₊₂ − r₋₂))/(12h)` keeps the truncation error
/// O(h⁴) negligible and the noise small: worst 1e-7 over the 16 cases at h = 3e-2 (measured).
const FD_REL_STEP: f64 = 3e-2;

/// Agreement of each Jacobian column with its finite-difference column, relative to the column's
/// max norm: the dual Jacobian is exact for the replayed steps, so what is left is the differences'
/// own error (≤ 1e-7, above); 1e-6 leaves a factor 10 of margin, and a wrong derivative
/// (a missed chain-rule term, a sign) shows up at 1e-3 or more.
const JACOBIAN_REL_TOL: f64 = 1e-6;

/// The f64 replay of the record reproduces the residuals of `propagate` to rounding (same steps,
/// same arithmetic); 1e-9 in units of σ.
const REPLAY_ABS_TOL: f64 = 1e-9;

struct Reference {
    problem: FitProblem,
    p_ref: Vec<f64>,
    /// Perturbation scale of each parameter (SI).
    scale: Vec<f64>,
}

/// The problem of REF-CAP-01 with its reference fit as the base point (built once).
fn reference() -> &'static Reference {
    static R: OnceLock<Reference> = OnceLock::new();
    R.get_or_init(|| {
        let shot = load_shot(&manifest().join("tests/data/reference/REF-CAP-01.toml")).unwrap();
        let config = FitConfig::load(&manifest().join("tests/data/ref-cap-01.fit.toml")).unwrap();
        let fit = fit_shot(&shot, &config).unwrap();
        let ctx = FlightContext::new(&shot.body, &shot.atmosphere, shot.facility.gravity_m_s2);
        let mut state = [0.0; 12];
        for (i, v) in fit.initial_state.values.iter().enumerate() {
            state[i] = if v.name.ends_with("_deg") {
                v.value.to_radians()
            } else {
                v.value
            };
        }
        let aero = fit.aero_model();
        let lay = ProblemSpec {
            shots: &[&shot],
            ctxs: &[ctx],
            config: &config,
            mach_ref: fit.mach_ref,
        }
        .build(&Stage {
            free_terms: &config.free,
            zero_terms: &[],
            aero_start: &|k| aero.term_value(k.coefficient, k.alpha_power, k.mach_power),
            states: &[state],
            rejected: &[BTreeSet::new()],
        });
        let problem = FitProblem {
            jacobian_tolerance: None,
            ..lay.problem
        };
        let scale = problem
            .params
            .iter()
            .zip(&lay.p0)
            .map(|(q, v)| match q.kind {
                ParamKind::Aero(_) => 0.03 * v.abs().max(0.05),
                ParamKind::State { index, .. } => match index {
                    0..=2 => 2e-3,                // position, m
                    3..=5 => 0.5,                 // velocity, m/s
                    6..=8 => 0.3f64.to_radians(), // attitude, rad
                    _ => 2.0,                     // body rates, rad/s
                },
            })
            .collect();
        assert_eq!(problem.n_params(), 18, "8 terms + 10 state parameters");
        Reference {
            problem,
            p_ref: lay.p0,
            scale,
        }
    })
}

/// Weighted residuals of block 0 at `p`, replaying `record` in f64 (the test's own residual code).
fn residuals_from_record(problem: &FitProblem, p: &[f64], record: &StepRecord) -> Vec<f64> {
    let blk = &problem.blocks[0];
    let aero = problem.aero(p);
    let y0 = state_from_params(&problem.state_params(0, p));
    let ys = replay(&blk.ctx, &aero, y0, record);
    blk.cells
        .iter()
        .map(|c| {
            let [x, y, z, pitch, yaw, roll] = outputs(&ys[c.time_index]);
            let d = match c.channel {
                Channel::X => c.value - x,
                Channel::Y => c.value - y,
                Channel::Z => c.value - z,
                Channel::Pitch => wrap_pi(c.value - pitch),
                Channel::Yaw => wrap_pi(c.value - yaw),
                Channel::Roll => wrap_pi(c.value - roll),
            };
            d / c.sigma
        })
        .collect()
}

proptest! {
    #![proptest_config(common::proptest_config(CASES))]

    /// The dual Jacobian equals central differences of the same discretisation, column by column.
    #[test]
    fn dual_jacobian_matches_finite_differences(u in proptest::collection::vec(-1.0f64..1.0, 18)) {
        let r = reference();
        let prob = &r.problem;
        let n = prob.n_params();
        let p: Vec<f64> = (0..n).map(|i| r.p_ref[i] + u[i] * r.scale[i]).collect();

        let lin = prob.linearise(&p).unwrap();
        let jac = lin.dense_jacobian(n);
        let (_, record) = prob.simulate_block(0, &p).unwrap();

        // The oracle reproduces the library's residuals at the base point.
        let r0 = residuals_from_record(prob, &p, &record);
        prop_assert_eq!(r0.len(), lin.r.len());
        let replay_err = r0.iter().zip(&lin.r).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        prop_assert!(replay_err <= REPLAY_ABS_TOL, "replay differs from residuals by {:e}", replay_err);

        let mut worst: f64 = 0.0;
        for j in 0..n {
            let h = FD_REL_STEP * r.scale[j];
            let at = |d: f64| {
                let mut q = p.clone();
                q[j] += d;
                residuals_from_record(prob, &q, &record)
            };
            let (rp, rm, rp2, rm2) = (at(h), at(-h), at(2.0 * h), at(-2.0 * h));
            let col_norm = (0..jac.nrows()).map(|i| jac[(i, j)].abs()).fold(0.0, f64::max);
            prop_assert!(col_norm > 0.0, "column {} ({}) is zero", j, prob.params[j].name);
            let err = (0..jac.nrows())
                .map(|i| ((8.0 * (rp[i] - rm[i]) - (rp2[i] - rm2[i])) / (12.0 * h) - jac[(i, j)]).abs())
                .fold(0.0, f64::max)
                / col_norm;
            worst = worst.max(err);
            prop_assert!(
                err <= JACOBIAN_REL_TOL,
                "column {} ({}): relative error {:e} (column max {:e})",
                j, prob.params[j].name, err, col_norm
            );
        }
        println!("worst relative column error {worst:.2e}");
    }
}
