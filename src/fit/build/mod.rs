//! The problem builder: a fit's shots, configuration and stage turned into a [`FitProblem`] and
//! its start ([`ProblemSpec::build`]); and the problem rebuilt at a fit's solution
//! ([`at_solution`]).

pub mod at_solution;
pub mod priors;
pub mod tables;

use crate::fit::config::{FitConfig, StateParam, TermKey, STATE_NAMES};
use crate::fit::core::problem::{AeroTerm, Cell, FitProblem, Param, ParamKind, ShotBlock};
use crate::input::{Channel, Shot};
use crate::physics::FlightContext;
use crate::simulate::IntegratorSettings;
use std::collections::BTreeSet;

/// Integrator tolerance of the Jacobian while iterating: 1e-5 gives sensitivities to ~1e-3
/// relative (trajectory errors ~2e-4 m, ~4e-3° on the reference capsule, by the measured tenfold
/// per decade), ample for the step direction at a fraction of the steps of the residual model;
/// the minimum is set by the accurate residuals and the covariance uses the exact Jacobian
/// (twin calibration identical to the 1e-6 setting).
pub const JACOBIAN_TOLERANCE: f64 = 1e-5;

/// Which state components are free for this shot.
pub fn free_states(shot: &Shot, config: &FitConfig) -> [bool; 12] {
    let roll_measured = shot.count(Channel::Roll) >= 2;
    let mut f = [true; 12];
    f[6] = roll_measured;
    f[9] = roll_measured || config.settings.fit_roll;
    f
}

/// The measured cells of a shot, minus rejected ones, as residual cells.
pub fn cells_of(shot: &Shot, rejected: &BTreeSet<(usize, Channel)>) -> Vec<Cell> {
    let mut cells = vec![];
    for (i, o) in shot.observations.iter().enumerate() {
        for c in Channel::ALL {
            if let Some(v) = o.get(c) {
                if !rejected.contains(&(i, c)) {
                    cells.push(Cell {
                        time_index: i,
                        channel: c,
                        value: v,
                        sigma: o.sigma[c.index()],
                    });
                }
            }
        }
    }
    cells
}

/// A built problem and its start.
pub struct Built {
    /// The problem (parameters, blocks).
    pub problem: FitProblem,
    /// Starting parameter vector.
    pub p0: Vec<f64>,
}

/// What stays the same over the stages of one fit: the shots (one, or a group's members sharing
/// the aerodynamic terms), their flight contexts, the configuration and the reference Mach number.
pub struct ProblemSpec<'a> {
    /// The shots, in block order.
    pub shots: &'a [&'a Shot],
    /// Each shot's flight context.
    pub ctxs: &'a [FlightContext],
    /// The fit configuration (held terms, bounds, constraints, held states, settings).
    pub config: &'a FitConfig,
    /// Reference Mach number of the Mach terms.
    pub mach_ref: f64,
}

/// One stage of a fit: which aerodynamic terms are free and which held at 0, where the free
/// parameters start, and which cells are rejected. The configuration's `[fixed]` terms are held at
/// their values in every stage.
pub struct Stage<'a> {
    /// Free aerodynamic terms, in parameter order.
    pub free_terms: &'a [TermKey],
    /// Terms held at 0 in this stage (the later stages free them).
    pub zero_terms: &'a [TermKey],
    /// Start of each free term (clamped to its bounds).
    pub aero_start: &'a dyn Fn(&TermKey) -> f64,
    /// Each shot's start state (SI; a held component takes its configured value).
    pub states: &'a [[f64; 12]],
    /// Each shot's rejected cells.
    pub rejected: &'a [BTreeSet<(usize, Channel)>],
}

impl ProblemSpec<'_> {
    /// The problem of `stage`: the free terms, then each shot's free state components.
    pub fn build(&self, stage: &Stage) -> Built {
        let ProblemSpec {
            shots,
            ctxs,
            config,
            mach_ref,
        } = *self;
        let Stage {
            free_terms,
            zero_terms,
            aero_start,
            states: state_start,
            rejected,
        } = *stage;
        let mut params = vec![];
        let mut p0 = vec![];
        let mut aero_terms = vec![];
        for k in free_terms {
            let (lo, hi) = config
                .bounds
                .iter()
                .find(|b| b.0 == *k)
                .map(|b| (b.1, b.2))
                .unwrap_or((f64::NEG_INFINITY, f64::INFINITY));
            aero_terms.push(AeroTerm {
                key: *k,
                param: Some(params.len()),
                held: 0.0,
            });
            p0.push(aero_start(k).clamp(lo, hi));
            params.push(Param {
                name: k.key(),
                kind: ParamKind::Aero(*k),
                lower: lo,
                upper: hi,
            });
        }
        for k in zero_terms {
            aero_terms.push(AeroTerm {
                key: *k,
                param: None,
                held: 0.0,
            });
        }
        for (k, v) in &config.fixed {
            aero_terms.push(AeroTerm {
                key: *k,
                param: None,
                held: *v,
            });
        }
        let multi = shots.len() > 1;
        let mut blocks = vec![];
        for (b, shot) in shots.iter().enumerate() {
            let free = free_states(shot, config);
            let mut base = state_start[b];
            let mut state_param = [None; 12];
            for i in 0..12 {
                if !free[i] {
                    // Held: the configured value (deg for angles) or the start's.
                    if let Some(v) = config.initial.get(&StateParam::ALL[i]) {
                        base[i] = StateParam::ALL[i].to_si(*v);
                    }
                    continue;
                }
                state_param[i] = Some(params.len());
                p0.push(base[i]);
                let name = if multi {
                    format!("{}:{}", shot.id, STATE_NAMES[i])
                } else {
                    STATE_NAMES[i].to_string()
                };
                params.push(Param {
                    name,
                    kind: ParamKind::State { block: b, index: i },
                    lower: f64::NEG_INFINITY,
                    upper: f64::INFINITY,
                });
            }
            blocks.push(ShotBlock {
                id: shot.id.clone(),
                ctx: ctxs[b],
                times_s: shot.observations.iter().map(|o| o.t_s).collect(),
                stations: shot
                    .observations
                    .iter()
                    .map(|o| o.station.clone())
                    .collect(),
                cells: cells_of(shot, &rejected[b]),
                state_base: base,
                state_param,
            });
        }
        let constraints = constraints_on(config, free_terms);
        let problem = FitProblem {
            mach_ref,
            aero_terms,
            params,
            blocks,
            constraints,
            priors: vec![],
            tables: config.tables.iter().map(|t| t.grid.clone()).collect(),
            integrator: IntegratorSettings {
                tolerance: config.settings.integrator_tolerance,
                // A real flight needs ~10³ steps; a trial point needing 50× more is a diverging
                // model, rejected by the solver as a failed step rather than integrated at length.
                max_steps: 50_000,
                ..Default::default()
            },
            jacobian_tolerance: None,
            cost: None,
        };
        let mut problem = with_jacobian_tolerance(problem);
        problem.priors = priors::prior_rows(&config.priors, &problem);
        Built { problem, p0 }
    }
}

/// `problem` with the Jacobian's integrator tolerance while iterating: [`JACOBIAN_TOLERANCE`], or
/// the accurate one (`None`) when the model has a table ([`FitProblem::has_table`]; a stage
/// holding its tables at 0, the staged start's, is smooth). A table's interpolant has kinks
/// (linear: at every knot; cubic: in its third derivative, and where it is clamped), where a
/// coarse discretisation's local error is of low order, and its knots are strongly correlated, so
/// the errors of a coarse derivative steer the steps along their weak directions: on the capsule
/// twin `tests/data/tables/T-CAP.toml` the fits with a 1e-5 Jacobian ran to the iteration limit
/// with 5 and with 8 knots (1e-6 and 1e-7: 55–107 iterations, some converging short of the
/// minimum); with the accurate one they converge in 15 and 21 (13 and 19 since stage 1 holds the
/// knots, docs/performance.md, "Tables, third pass"). Taking only the knots' columns
/// from the accurate mesh and the others' from the coarse one fails the same way (106 iterations
/// with 5 knots; 60 with 8, stopping 0.8 above the minimum): the whole Jacobian must be accurate.
fn with_jacobian_tolerance(problem: FitProblem) -> FitProblem {
    FitProblem {
        jacobian_tolerance: (!problem.has_table()).then_some(JACOBIAN_TOLERANCE),
        ..problem
    }
}

/// The configuration's linear constraints on the free terms of a stage, by parameter index (a row
/// naming no free term is left out: its terms are held in this stage).
fn constraints_on(config: &FitConfig, free_terms: &[TermKey]) -> Vec<(Vec<(usize, f64)>, f64)> {
    let mut constraints = vec![];
    for (row, le) in &config.constraints {
        let mut r = vec![];
        for (k, w) in row {
            if let Some(i) = free_terms.iter().position(|f| f == k) {
                r.push((i, *w));
            }
        }
        if !r.is_empty() {
            constraints.push((r, *le));
        }
    }
    constraints
}
