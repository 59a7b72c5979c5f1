//! The identification problem rebuilt at a fit's solution, from the result alone: the same
//! parameter layout as [`fit_shot`](crate::fit::single::fit_shot) (free terms in the result's order,
//! then the free initial-state components), the same rejected cells, the accurate Jacobian.
//!
//! Used after a fit by the coloured-residual covariance ([`crate::fit::studies::whiteness`]), the Monte Carlo
//! replicas ([`crate::fit::studies::monte_carlo`]) and the warm starts of model selection ([`crate::fit::studies::select`]).

use crate::fit::build::{ProblemSpec, Stage};
use crate::fit::config::{FitConfig, TableSpec, TermKey, STATE_NAMES};
use crate::fit::core::problem::{FitProblem, Linearisation};
use crate::fit::result::FitResult;
use crate::input::{Channel, Shot};
use std::collections::BTreeSet;
use std::sync::Arc;

/// A problem, the fitted parameter vector and the exact linearisation there.
#[derive(Debug, Clone)]
pub struct AtSolution {
    /// The problem (one shot block).
    pub problem: FitProblem,
    /// Parameters at the solution (SI, radians).
    pub p: Vec<f64>,
    /// Residuals and exact Jacobian at `p`.
    pub lin: Linearisation,
}

/// The rejected cells of a result, as `(observation index, channel)`.
pub fn rejected_cells(fit: &FitResult) -> BTreeSet<(usize, Channel)> {
    let mut out = BTreeSet::new();
    for (i, st) in fit.stations.iter().enumerate() {
        for col in &st.rejected {
            if let Some(c) = Channel::ALL.iter().find(|c| c.column() == col) {
                out.insert((i, *c));
            }
        }
    }
    out
}

/// The fitted 12-component initial state of a result in SI units (angles in rad).
pub fn state_of(fit: &FitResult) -> [f64; 12] {
    let mut s = [0.0; 12];
    for (i, name) in STATE_NAMES.iter().enumerate() {
        let v = fit.initial_state.get(name).unwrap_or(0.0);
        s[i] = if name.ends_with("_deg") {
            v.to_radians()
        } else {
            v
        };
    }
    s
}

/// The free terms of a result, in its order.
pub fn free_terms(fit: &FitResult) -> Vec<TermKey> {
    fit.coefficients
        .iter()
        .filter(|c| !c.fixed)
        .map(|c| c.term_key())
        .collect()
}

/// The configuration that produced `fit`: `config` itself (with the spin fitted when the fit
/// freed an estimated one), or with the free terms of the model that model selection chose (`fit.selection`, with its table when it chose one) at the fit's
/// reference Mach; the knots the fit held are held at their values.
pub fn chosen_config(config: &FitConfig, fit: &FitResult) -> FitConfig {
    // A spin the fit estimated and freed (the start's `spin`) is free here too.
    let mut used = match fit.start.spin.is_some() {
        true => config.with_spin_fitted(),
        false => config.clone(),
    };
    if let Some(sel) = &fit.selection {
        used.free = sel
            .chosen
            .iter()
            .filter_map(|k| TermKey::parse(k))
            .collect();
        used.mach_ref = Some(fit.mach_ref);
        // A table the selection chose, on the fit's own grid.
        for g in &fit.tables {
            if used.table(g.coefficient).is_none() {
                used.tables.push(TableSpec {
                    grid: Arc::new(g.clone()),
                    starts: None,
                });
            }
        }
    }
    // The knots the fit held (not reached by the data, or a directional table's 0° knot) at
    // their held values.
    for c in fit.coefficients.iter().filter(|c| c.fixed && c.is_knot()) {
        if let Some(k) = TermKey::parse(&c.key) {
            if !used.fixed.iter().any(|f| f.0 == k) {
                used.fixed.push((k, c.value));
            }
        }
    }
    used
}

/// Rebuild the single-shot problem of `fit` (made of `shot` with `config`) and linearise it at
/// the solution with the accurate integrator. `None` when the model cannot be simulated there.
pub fn at_solution(shot: &Shot, config: &FitConfig, fit: &FitResult) -> Option<AtSolution> {
    let config = &chosen_config(config, fit);
    let ctx = shot.flight_context();
    let free = free_terms(fit);
    let value = |k: &TermKey| fit.term(&k.key()).map(|c| c.value).unwrap_or(0.0);
    let lay = ProblemSpec {
        shots: &[shot],
        ctxs: &[ctx],
        config,
        mach_ref: fit.mach_ref,
    }
    .build(&Stage {
        free_terms: &free,
        zero_terms: &[],
        aero_start: &value,
        states: &[state_of(fit)],
        rejected: &[rejected_cells(fit)],
    });
    let problem = lay.problem.exact();
    let lin = problem.linearise(&lay.p0).ok()?;
    Some(AtSolution {
        problem,
        p: lay.p0,
        lin,
    })
}
