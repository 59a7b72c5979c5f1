//! The identification problem: a named, bounded parameter vector mapped to weighted residuals
//! `(measured − model)/σ` and their exact Jacobian.
//!
//! The problem is made of shot blocks that share the aerodynamic parameters and each own their
//! initial state (one block for a single fit, several for a multiple fit). The Jacobian of a block
//! is computed by replaying the integrator's recorded steps with dual numbers
//! ([`crate::simulate::replay`]), up to [`MAX_LANES`] parameters at a time: the exact derivative of the
//! discretised model, no difference steps to tune.

use crate::fit::config::{TermKey, STATE_NAMES};
use crate::input::Channel;
use crate::physics::frames::{euler_from_quat, quat_from_euler, wrap_pi};
use crate::physics::scalar::Scalar;
use crate::physics::table::{Table, TableGrid};
use crate::physics::{AeroModel, FlightContext, StateVector, Term};
use crate::simulate::{propagate, replay, IntegratorSettings, SimError, StepRecord};
use nalgebra::{Const, DMatrix, U1};
use num_dual::DualSVec64;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

/// Most derivative directions carried per dual-number replay (wider duals spill registers and
/// gain little: the value part is only recomputed once per pass). 12 rather than 10 so that the
/// 21–24 columns of a fit with a 5- to 8-knot table run as two passes on two threads, one per
/// core, instead of four 6-lane passes, two per core: 10.5 → 8.9 µs per replayed step of the
/// 8-knot fit of `tests/data/tables/T-CAP.toml` (docs/performance.md, "Tables, third pass"). A
/// problem of up to 20 columns is split as before.
pub const MAX_LANES: usize = 12;

/// The lane width in which a Jacobian's cost is counted ([`FitProblem::cost`], the start race's
/// budgets): one unit per replayed step and pass of up to 10 directions, the width the race's
/// budget factors were measured with, so that widening [`MAX_LANES`] changes no race's decision.
const COST_LANES: usize = 10;

/// What a parameter is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ParamKind {
    /// An aerodynamic term, shared by all blocks.
    Aero(TermKey),
    /// Initial-state component `index` (see [`STATE_NAMES`]) of block `block`.
    State {
        /// Block (shot) index.
        block: usize,
        /// Index into [`STATE_NAMES`].
        index: usize,
    },
}

/// A free parameter (SI internally: angles in rad).
#[derive(Debug, Clone, PartialEq)]
pub struct Param {
    /// Name (term name or state name; prefixed by the shot id in multiple fits).
    pub name: String,
    /// What it is.
    pub kind: ParamKind,
    /// Lower bound (−∞ when none).
    pub lower: f64,
    /// Upper bound (+∞ when none).
    pub upper: f64,
}

/// Linear constraints `Σ w_j p_j ≤ le` (as [`FitProblem::constraints`]).
pub type Constraints = [(Vec<(usize, f64)>, f64)];

/// An aerodynamic term of the problem: free (a parameter) or held at a value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AeroTerm {
    /// Which term.
    pub key: TermKey,
    /// Its parameter index when free.
    pub param: Option<usize>,
    /// Its value when held (unused when free).
    pub held: f64,
}

/// Relative closeness to a bound that counts as "at the bound": 1e-7 × (1 + |bound|), far below
/// any σ and above the QP solver's feasibility tolerance (a parameter it leaves at a bound is
/// within ~1e-9 of it).
pub const AT_BOUND_REL: f64 = 1e-7;

impl Param {
    /// Whether `v` is at one of this parameter's bounds ([`AT_BOUND_REL`]).
    pub fn at_bound(&self, v: f64) -> bool {
        let near = |b: f64| b.is_finite() && (v - b).abs() <= AT_BOUND_REL * (1.0 + b.abs());
        near(self.lower) || near(self.upper)
    }
}

/// One measured cell that contributes a residual.
#[derive(Debug, Clone, PartialEq)]
pub struct Cell {
    /// Index of the station time in the block's `times_s`.
    pub time_index: usize,
    /// Channel.
    pub channel: Channel,
    /// Measured value, SI.
    pub value: f64,
    /// 1-σ, SI.
    pub sigma: f64,
}

/// One shot of the problem.
#[derive(Debug, Clone)]
pub struct ShotBlock {
    /// Shot id.
    pub id: String,
    /// Air, body, gravity.
    pub ctx: FlightContext,
    /// Station times, s (the first is the epoch of the initial state).
    pub times_s: Vec<f64>,
    /// Station ids, parallel to `times_s`.
    pub stations: Vec<String>,
    /// Cells that contribute residuals.
    pub cells: Vec<Cell>,
    /// Values of all 12 state parameters (held ones stay; free ones are overwritten by p).
    pub state_base: [f64; 12],
    /// Parameter index of each free state component.
    pub state_param: [Option<usize>; 12],
}

/// A prior as a pseudo-observation: `value ± sigma` of the linear functional
/// `offset + Σ w_j p_j` of the free aerodynamic parameters (the model is linear in its terms, so a
/// coefficient at a point, an effective damping or a term itself is such a functional; `offset`
/// is the held terms' part). Its residual `(value − functional)/σ` follows the data's
/// (Tarantola, *Inverse Problem Theory*, SIAM 2005, §3.2).
#[derive(Debug, Clone, PartialEq)]
pub struct PriorRow {
    /// The prior's name (`Cm.a1`, `Cmqs,eff(A 5°, M 2)`).
    pub label: String,
    /// Where it was written (`[priors]`, `prior[0]`, `cfd.csv line 4`).
    pub source: String,
    /// `(parameter index, w_j)`, ascending indices.
    pub weights: Vec<(usize, f64)>,
    /// The held terms' part of the functional.
    pub offset: f64,
    /// Prior value.
    pub value: f64,
    /// Its 1σ.
    pub sigma: f64,
}

impl PriorRow {
    /// The functional at `p`.
    pub fn functional(&self, p: &[f64]) -> f64 {
        self.offset + self.weights.iter().map(|&(j, w)| w * p[j]).sum::<f64>()
    }

    /// The weighted residual at `p`.
    pub fn residual(&self, p: &[f64]) -> f64 {
        (self.value - self.functional(p)) / self.sigma
    }
}

/// The whole problem.
#[derive(Debug, Clone)]
pub struct FitProblem {
    /// Reference Mach number.
    pub mach_ref: f64,
    /// Aerodynamic terms, free and held.
    pub aero_terms: Vec<AeroTerm>,
    /// Free parameters.
    pub params: Vec<Param>,
    /// Shot blocks.
    pub blocks: Vec<ShotBlock>,
    /// Linear constraints `Σ w_j p_j ≤ le` over parameter indices.
    pub constraints: Vec<(Vec<(usize, f64)>, f64)>,
    /// Priors, whose residuals follow the data's (one more Jacobian block, the last, over the
    /// free aerodynamic parameters).
    pub priors: Vec<PriorRow>,
    /// The grids of the coefficient tables; their knots are among `aero_terms`.
    pub tables: Vec<Arc<TableGrid>>,
    /// Integrator settings.
    pub integrator: IntegratorSettings,
    /// When set, the Jacobian is the exact derivative of a coarser discretisation at this
    /// tolerance (cheaper; used while iterating). The residuals always use `integrator`, so the
    /// minimum found is that of the accurate model; the covariance uses the accurate Jacobian.
    pub jacobian_tolerance: Option<f64>,
    /// When set, every simulation adds its integration steps here (a dual-number replay its
    /// steps once per pass of up to [`COST_LANES`] directions; a simulation stopped at `max_steps` that many): the deterministic
    /// cost of a run, by which raced start candidates are budgeted (`fit::single`).
    pub cost: Option<Arc<AtomicUsize>>,
}

/// Residuals at a point with the step records that produced them.
#[derive(Debug, Clone)]
pub struct Evaluation {
    /// Weighted residuals, all blocks stacked.
    pub r: Vec<f64>,
    /// The accurate simulation's step record of each block.
    pub records: Vec<StepRecord>,
}

impl Evaluation {
    /// χ².
    pub fn chi2(&self) -> f64 {
        self.r.iter().map(|v| v * v).sum()
    }
}

/// Residuals and Jacobian of the problem at a point.
#[derive(Debug, Clone)]
pub struct Linearisation {
    /// Weighted residuals, all blocks stacked (the priors' last).
    pub r: Vec<f64>,
    /// Per block: the parameter indices of the block's Jacobian columns and the dense block
    /// (rows = the block's residuals). The full Jacobian is block-sparse. With priors, the last
    /// block is theirs ([`Linearisation::n_prior`] rows over the free aerodynamic parameters).
    pub blocks: Vec<(Vec<usize>, DMatrix<f64>)>,
    /// Rows of the priors' block (0: no priors, no such block).
    pub n_prior: usize,
    /// The accurate simulation's step record of each block at this point (the mesh on which
    /// trial points near it are evaluated, [`FitProblem::evaluate_on`]).
    pub records: Vec<StepRecord>,
}

impl Linearisation {
    /// χ².
    pub fn chi2(&self) -> f64 {
        self.r.iter().map(|v| v * v).sum()
    }

    /// `JᵀJ` (n × n, dense) and `Jᵀr`.
    pub fn normal_equations(&self, n: usize) -> (DMatrix<f64>, Vec<f64>) {
        let mut h = DMatrix::zeros(n, n);
        let mut g = vec![0.0; n];
        let mut row0 = 0;
        for (cols, j) in &self.blocks {
            let jtj = j.tr_mul(j);
            for (a, &ca) in cols.iter().enumerate() {
                for (b, &cb) in cols.iter().enumerate() {
                    h[(ca, cb)] += jtj[(a, b)];
                }
                let mut s = 0.0;
                for i in 0..j.nrows() {
                    s += j[(i, a)] * self.r[row0 + i];
                }
                g[ca] += s;
            }
            row0 += j.nrows();
        }
        (h, g)
    }

    /// The linearisation of the data alone: the priors' block and rows left out.
    pub fn data_only(&self) -> Linearisation {
        if self.n_prior == 0 {
            return self.clone();
        }
        let m = self.r.len() - self.n_prior;
        Linearisation {
            r: self.r[..m].to_vec(),
            blocks: self.blocks[..self.blocks.len() - 1].to_vec(),
            n_prior: 0,
            records: self.records.clone(),
        }
    }

    /// The linearisation with the priors' rows (residuals and Jacobian) multiplied by `w`: their
    /// information `w² H_p` (the scaled covariance's, [`crate::fit::assess`]).
    pub fn priors_weighted(&self, w: f64) -> Linearisation {
        let mut out = self.clone();
        if self.n_prior == 0 {
            return out;
        }
        let m = self.r.len() - self.n_prior;
        out.r[m..].iter_mut().for_each(|v| *v *= w);
        if let Some(last) = out.blocks.last_mut() {
            last.1 *= w;
        }
        out
    }

    /// The dense Jacobian (rows = all residuals).
    pub fn dense_jacobian(&self, n: usize) -> DMatrix<f64> {
        let m = self.r.len();
        let mut out = DMatrix::zeros(m, n);
        let mut row0 = 0;
        for (cols, j) in &self.blocks {
            for i in 0..j.nrows() {
                for (a, &c) in cols.iter().enumerate() {
                    out[(row0 + i, c)] = j[(i, a)];
                }
            }
            row0 += j.nrows();
        }
        out
    }
}

/// Model outputs `[X, Y, Z, θ, ψ, φ]` of a state.
#[inline]
pub fn outputs<T: Scalar>(y: &StateVector<T>) -> [T; 6] {
    let (roll, pitch, yaw) = euler_from_quat(&[y[6], y[7], y[8], y[9]]);
    [y[0], y[1], y[2], pitch, yaw, roll]
}

fn channel_output<T: Scalar>(o: &[T; 6], c: Channel) -> T {
    match c {
        Channel::X => o[0],
        Channel::Y => o[1],
        Channel::Z => o[2],
        Channel::Pitch => o[3],
        Channel::Yaw => o[4],
        Channel::Roll => o[5],
    }
}

/// State vector from the 12 state parameters `[x, y, z, vx, vy, vz, φ, θ, ψ, p, q, r]` (SI).
pub fn state_from_params<T: Scalar>(s: &[T; 12]) -> StateVector<T> {
    let q = quat_from_euler(s[6], s[7], s[8]);
    [
        s[0], s[1], s[2], s[3], s[4], s[5], q[0], q[1], q[2], q[3], s[9], s[10], s[11],
    ]
}

impl FitProblem {
    /// The problem with the accurate Jacobian (`jacobian_tolerance` off: the integrator's own
    /// tolerance), for the covariance and the assessment at a solution.
    pub fn exact(self) -> FitProblem {
        FitProblem {
            jacobian_tolerance: None,
            ..self
        }
    }

    /// Integration steps counted so far ([`FitProblem::cost`]; 0 without a counter).
    pub fn cost_so_far(&self) -> usize {
        self.cost.as_ref().map_or(0, |c| c.load(Ordering::Relaxed))
    }

    /// Count `steps` into [`FitProblem::cost`].
    fn count(&self, steps: usize) {
        if let Some(c) = &self.cost {
            c.fetch_add(steps, Ordering::Relaxed);
        }
    }

    /// The steps a simulation took, or its budget when it ran out of steps.
    fn count_result<T>(&self, r: &Result<T, SimError>, steps: impl Fn(&T) -> usize, max: usize) {
        match r {
            Ok(v) => self.count(steps(v)),
            Err(SimError::TooManySteps { .. }) => self.count(max),
            Err(_) => {}
        }
    }

    /// Whether the model has a coefficient table: a free knot, or a held one that is not 0 (a
    /// stage that holds its tables at 0, the staged start's, is a smooth polynomial model).
    pub fn has_table(&self) -> bool {
        self.aero_terms
            .iter()
            .any(|a| a.key.knot.is_some() && (a.param.is_some() || a.held != 0.0))
    }

    /// Number of free parameters.
    pub fn n_params(&self) -> usize {
        self.params.len()
    }

    /// Number of residuals: the measured cells' and the priors'.
    pub fn n_residuals(&self) -> usize {
        self.n_data_residuals() + self.priors.len()
    }

    /// Number of the measured cells' residuals.
    pub fn n_data_residuals(&self) -> usize {
        self.blocks.iter().map(|b| b.cells.len()).sum()
    }

    /// The priors' residuals at `p`, appended to `r`.
    fn prior_residuals(&self, p: &[f64], r: &mut Vec<f64>) {
        r.extend(self.priors.iter().map(|q| q.residual(p)));
    }

    /// The priors' Jacobian block: columns the free aerodynamic parameters, `∂r/∂p_j = −w_j/σ`.
    fn prior_block(&self) -> (Vec<usize>, DMatrix<f64>) {
        let cols: Vec<usize> = self.aero_terms.iter().filter_map(|a| a.param).collect();
        let mut j = DMatrix::zeros(self.priors.len(), cols.len());
        for (i, q) in self.priors.iter().enumerate() {
            for &(c, w) in &q.weights {
                if let Some(k) = cols.iter().position(|&x| x == c) {
                    j[(i, k)] = -w / q.sigma;
                }
            }
        }
        (cols, j)
    }

    /// The aerodynamic model at parameters `p` (any scalar type).
    pub fn aero<T: Scalar>(&self, p: &[T]) -> AeroModel<T> {
        let value = |a: &AeroTerm| match a.param {
            Some(i) => p[i],
            None => T::from(a.held),
        };
        let mut values: Vec<Vec<T>> = self
            .tables
            .iter()
            .map(|g| vec![T::from(0.0); g.n_knots()])
            .collect();
        let mut terms = Vec::with_capacity(self.aero_terms.len());
        for a in &self.aero_terms {
            let Some(k) = a.key.knot else {
                terms.push(Term {
                    coefficient: a.key.coefficient,
                    alpha_form: a.key.alpha_form,
                    alpha_power: a.key.alpha_power,
                    mach_power: a.key.mach_power,
                    value: value(a),
                });
                continue;
            };
            let slot = self.tables.iter().enumerate().find_map(|(t, g)| {
                (g.coefficient == a.key.coefficient)
                    .then(|| g.knot_index(k.alpha_milli, k.mach_milli).map(|i| (t, i)))
                    .flatten()
            });
            if let Some((t, i)) = slot {
                values[t][i] = value(a);
            }
        }
        AeroModel {
            mach_ref: self.mach_ref,
            terms,
            tables: self
                .tables
                .iter()
                .zip(values)
                .map(|(g, v)| Table::new(g.clone(), v))
                .collect(),
            mach_limits: None,
        }
    }

    /// The 12 state parameters of block `b` at `p`.
    pub fn state_params<T: Scalar>(&self, b: usize, p: &[T]) -> [T; 12] {
        let blk = &self.blocks[b];
        let mut s = [T::from(0.0); 12];
        for (i, v) in s.iter_mut().enumerate() {
            *v = match blk.state_param[i] {
                Some(j) => p[j],
                None => T::from(blk.state_base[i]),
            };
        }
        s
    }

    /// Simulate block `b` at `p` (f64): the states at its station times and the step record.
    pub fn simulate_block(
        &self,
        b: usize,
        p: &[f64],
    ) -> Result<(Vec<StateVector<f64>>, StepRecord), SimError> {
        let blk = &self.blocks[b];
        let aero = self.aero(p);
        let y0 = state_from_params(&self.state_params(b, p));
        let t0 = blk.times_s[0];
        let prop = propagate(&blk.ctx, &aero, t0, y0, &blk.times_s, self.integrator);
        self.count_result(&prop, |p| p.record.len(), self.integrator.max_steps);
        let prop = prop?;
        Ok((prop.states, prop.record))
    }

    /// Each station's (α_t deg, Mach) along block `b`'s trajectory at `p`, or `None` when it
    /// cannot be simulated.
    pub fn station_flows(&self, b: usize, p: &[f64]) -> Option<Vec<(f64, f64)>> {
        let (states, _) = self.simulate_block(b, p).ok()?;
        let ctx = &self.blocks[b].ctx;
        Some(
            states
                .iter()
                .map(|y| {
                    let fa = crate::physics::eom::flow_angles(y, ctx);
                    (fa.alpha_t_rad.to_degrees(), fa.mach)
                })
                .collect(),
        )
    }

    fn block_residuals(&self, b: usize, states: &[StateVector<f64>], out: &mut Vec<f64>) {
        let blk = &self.blocks[b];
        let outs: Vec<[f64; 6]> = states.iter().map(outputs).collect();
        for c in &blk.cells {
            let m = channel_output(&outs[c.time_index], c.channel);
            let d = if c.channel.is_angle() {
                wrap_pi(c.value - m)
            } else {
                c.value - m
            };
            out.push(d / c.sigma);
        }
    }

    /// Weighted residuals at `p`.
    pub fn residuals(&self, p: &[f64]) -> Result<Vec<f64>, SimError> {
        Ok(self.evaluate(p)?.r)
    }

    /// Weighted residuals at `p` and the step records of the accurate simulation, from which
    /// [`FitProblem::linearise_at`] builds the Jacobian without simulating again.
    ///
    /// The blocks (shots of a group) are simulated in parallel on the current rayon pool and
    /// joined in block order, so the result does not depend on the thread count; a failure is
    /// that of the first failing block.
    pub fn evaluate(&self, p: &[f64]) -> Result<Evaluation, SimError> {
        use rayon::prelude::*;
        let per_block: Vec<Result<(Vec<f64>, StepRecord), SimError>> = (0..self.blocks.len())
            .into_par_iter()
            .map(|b| {
                let (states, record) = self.simulate_block(b, p)?;
                let mut r = Vec::with_capacity(self.blocks[b].cells.len());
                self.block_residuals(b, &states, &mut r);
                Ok((r, record))
            })
            .collect();
        let mut r = Vec::with_capacity(self.n_residuals());
        let mut records = Vec::with_capacity(self.blocks.len());
        for blk in per_block {
            let (rb, record) = blk?;
            r.extend(rb);
            records.push(record);
        }
        self.prior_residuals(p, &mut r);
        Ok(Evaluation { r, records })
    }

    /// Weighted residuals at `p` on the fixed step sequences `records` (a frozen mesh, e.g. that
    /// of a nearby point's accurate simulation): a smooth function of `p` whose derivative is the
    /// Jacobian's, without the jumps of a re-chosen adaptive mesh. The records are returned with
    /// the residuals.
    pub fn evaluate_on(&self, p: &[f64], records: &[StepRecord]) -> Result<Evaluation, SimError> {
        use rayon::prelude::*;
        let per_block: Vec<Result<Vec<f64>, SimError>> = (0..self.blocks.len())
            .into_par_iter()
            .map(|b| {
                let blk = &self.blocks[b];
                let aero = self.aero(p);
                let y0 = state_from_params(&self.state_params(b, p));
                let states = replay(&blk.ctx, &aero, y0, &records[b]);
                if self.cost.is_some() {
                    self.count(records[b].len());
                }
                if states.iter().flatten().any(|v| !v.is_finite()) {
                    return Err(SimError::NonFinite {
                        t_s: blk.times_s[0],
                    });
                }
                let mut r = Vec::with_capacity(blk.cells.len());
                self.block_residuals(b, &states, &mut r);
                Ok(r)
            })
            .collect();
        let mut r = Vec::with_capacity(self.n_residuals());
        for blk in per_block {
            r.extend(blk?);
        }
        self.prior_residuals(p, &mut r);
        Ok(Evaluation {
            r,
            records: records.to_vec(),
        })
    }

    /// Parameter indices that influence block `b`: the free aero terms then its own free states.
    pub fn block_columns(&self, b: usize) -> Vec<usize> {
        let mut cols: Vec<usize> = self.aero_terms.iter().filter_map(|a| a.param).collect();
        cols.extend(self.blocks[b].state_param.iter().flatten().copied());
        cols
    }

    /// Residuals and exact Jacobian at `p`.
    pub fn linearise(&self, p: &[f64]) -> Result<Linearisation, SimError> {
        let e = self.evaluate(p)?;
        self.linearise_at(p, e)
    }

    /// The linearisation at `p` from its [`Evaluation`] (the residuals are kept, the Jacobian is
    /// added): the solver evaluates a trial point once and only differentiates it if accepted.
    /// Blocks are differentiated in parallel (and each block's passes too), joined in order.
    pub fn linearise_at(&self, p: &[f64], e: Evaluation) -> Result<Linearisation, SimError> {
        use rayon::prelude::*;
        let per_block: Vec<Result<_, SimError>> = e
            .records
            .par_iter()
            .enumerate()
            .map(|(b, accurate)| self.linearise_block(b, p, accurate.clone()))
            .collect();
        let mut blocks = per_block.into_iter().collect::<Result<Vec<_>, _>>()?;
        if !self.priors.is_empty() {
            blocks.push(self.prior_block());
        }
        Ok(Linearisation {
            r: e.r,
            blocks,
            n_prior: self.priors.len(),
            records: e.records,
        })
    }

    /// Columns and Jacobian of block `b` at `p`, from the step record of its accurate simulation.
    fn linearise_block(
        &self,
        b: usize,
        p: &[f64],
        accurate: StepRecord,
    ) -> Result<(Vec<usize>, DMatrix<f64>), SimError> {
        let record = match self.jacobian_tolerance {
            Some(tol) => {
                let blk = &self.blocks[b];
                let aero = self.aero(p);
                let y0 = state_from_params(&self.state_params(b, p));
                let coarse = IntegratorSettings {
                    tolerance: tol,
                    ..self.integrator
                };
                let prop = propagate(&blk.ctx, &aero, blk.times_s[0], y0, &blk.times_s, coarse);
                self.count_result(&prop, |p| p.record.len(), coarse.max_steps);
                prop?.record
            }
            None => accurate,
        };
        let cols = self.block_columns(b);
        if self.cost.is_some() {
            let passes = cols.len().max(1).div_ceil(COST_LANES);
            self.count(record.len() * passes);
        }
        let j = self.block_jacobian(b, p, &cols, &record);
        if j.iter().any(|v| !v.is_finite()) {
            return Err(SimError::NonFinite {
                t_s: self.blocks[b].times_s[0],
            });
        }
        Ok((cols, j))
    }

    /// Jacobian of block `b` over columns `cols`, replaying `record` with dual numbers in passes of
    /// up to [`MAX_LANES`] directions. The passes run in parallel on the current rayon pool (the
    /// campaign's `--jobs` pool, or the global one), their count rounded up to a multiple of its
    /// threads so that they finish together, and the lane count is the narrowest that covers the
    /// columns in that many passes (18 columns on 2 threads: two passes of 9 directions in 10-lane
    /// duals). Every derivative direction is computed by the same operations whatever the lane
    /// grouping, so the Jacobian is bit-identical for any thread count.
    fn block_jacobian(
        &self,
        b: usize,
        p: &[f64],
        cols: &[usize],
        record: &StepRecord,
    ) -> DMatrix<f64> {
        let threads = rayon::current_num_threads().max(1);
        let n = cols.len().max(1);
        let mut passes = n.div_ceil(MAX_LANES);
        if threads > 1 {
            passes = passes.div_ceil(threads) * threads;
        }
        let passes = passes.min(n.div_ceil(2)).max(1);
        match n.div_ceil(passes) {
            0..=2 => self.block_jacobian_lanes::<2>(b, p, cols, record),
            3..=4 => self.block_jacobian_lanes::<4>(b, p, cols, record),
            5..=6 => self.block_jacobian_lanes::<6>(b, p, cols, record),
            7..=8 => self.block_jacobian_lanes::<8>(b, p, cols, record),
            9..=10 => self.block_jacobian_lanes::<10>(b, p, cols, record),
            _ => self.block_jacobian_lanes::<MAX_LANES>(b, p, cols, record),
        }
    }

    fn block_jacobian_lanes<const N: usize>(
        &self,
        b: usize,
        p: &[f64],
        cols: &[usize],
        record: &StepRecord,
    ) -> DMatrix<f64> {
        use rayon::prelude::*;
        let blk = &self.blocks[b];
        let passes: Vec<Vec<f64>> = cols
            .par_chunks(N)
            .map(|chunk| {
                let mut pd: Vec<DualSVec64<N>> =
                    p.iter().map(|&v| DualSVec64::from_re(v)).collect();
                for (k, &c) in chunk.iter().enumerate() {
                    pd[c] = DualSVec64::from_re(p[c]).derivative(k);
                }
                let aero = self.aero(&pd);
                let y0 = state_from_params(&self.state_params(b, &pd));
                let ys = replay(&blk.ctx, &aero, y0, record);
                let outs: Vec<[DualSVec64<N>; 6]> = ys.iter().map(outputs).collect();
                // Row-major within the pass: row, then the pass's directions.
                let mut out = Vec::with_capacity(blk.cells.len() * chunk.len());
                for c in &blk.cells {
                    let m = channel_output(&outs[c.time_index], c.channel);
                    let d = m.eps.unwrap_generic(Const::<N>, U1);
                    for k in 0..chunk.len() {
                        // r = (meas − model)/σ  ⇒  ∂r/∂p = −∂model/∂p / σ.
                        out.push(-d[k] / c.sigma);
                    }
                }
                out
            })
            .collect();
        let mut j = DMatrix::zeros(blk.cells.len(), cols.len());
        for (pass_i, (vals, chunk)) in passes.iter().zip(cols.chunks(N)).enumerate() {
            let w = chunk.len();
            for row in 0..blk.cells.len() {
                for k in 0..w {
                    j[(row, pass_i * N + k)] = vals[row * w + k];
                }
            }
        }
        j
    }

    /// Name of state component `i` in result units.
    pub fn state_name(i: usize) -> &'static str {
        STATE_NAMES[i]
    }
}
