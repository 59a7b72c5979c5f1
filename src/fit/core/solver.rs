//! Bounded Levenberg–Marquardt, driven through argmin's `Executor`.
//!
//! Each step solves the quadratic programme
//! `min ½ dᵀ(JᵀJ + λD)d + (Jᵀr)ᵀd  s.t.  lb − p ≤ d ≤ ub − p,  A(p + d) ≤ b`
//! with clarabel (Goulart & Chen, "Clarabel: an interior-point solver for conic programs with
//! quadratic objectives", arXiv:2405.12762, 2024). `D = diag(JᵀJ)` is Marquardt's scaling
//! (Marquardt 1963, *J. SIAM* 11(2), 431–441); λ follows Nielsen's gain-ratio update (Madsen,
//! Nielsen & Tingleff, *Methods for Non-Linear Least Squares Problems*, 2nd ed., 2004, §3.2,
//! eq. 3.16). The solver knows nothing of ballistics: it sees a [`FitProblem`] as residuals and a
//! Jacobian.
//!
//! Trial points are evaluated on the current point's integration mesh (its accurate simulation's
//! step sequence, [`FitProblem::evaluate_on`]): on a fixed mesh the residuals are a smooth
//! function of the parameters whose derivative is the Jacobian's, so the gain ratio and the
//! convergence test compare like with like. A re-chosen adaptive mesh jumps — by ~0.002 in the
//! residual norm on the table twin `tests/data/tables/T-CAP.toml` (finite differences of 1e-6
//! relative disagreed with the exact Jacobian by 90 % on CN.a1, 1e-7 by 1e-5), as much as the
//! last steps of a correlated fit gain — and the fit crawls (that twin's 8-knot table: stalled
//! after 72 iterations; on the mesh of the current point, converged in 21 at a χ² lower by 0.05).
//! This is Bock's internal numerical differentiation applied to the step test (H. G. Bock,
//! "Numerical treatment of inverse problems in chemical reaction kinetics", Springer Series in
//! Chemical Physics 18, 1981, 102–125). An accepted point is simulated afresh on its own mesh,
//! whose χ² it carries. This is done for a model with a table ([`FitProblem::has_table`]) only: a
//! polynomial model is smooth, its re-chosen mesh moves the residuals by far less (finite
//! differences agree with its Jacobian to 1e-6 on the same twin), and the fresh simulation of each
//! accepted point would cost 13 % of its fit (criterion, `--bench tables`: 42.8 → 48.4 ms) for the
//! same minimum.

use crate::fit::core::normal::NormalEquations;
use crate::fit::core::problem::{FitProblem, Linearisation};
use crate::fit::core::qp::bounded_step;
use crate::fit::result::IterationRecord;
use argmin::core::{
    Executor, IterState, Problem, Solver, State, TerminationReason, TerminationStatus, KV,
};
use nalgebra::{DMatrix, DVector};
use std::time::Instant;

/// argmin iteration state of the LM solver.
pub type LmState = IterState<Vec<f64>, (), (), (), (), f64>;

/// Starting damping λ relative to the Marquardt scaling diag(JᵀJ). The fits start near their
/// minimum (the epicyclic start, the staged linear fit, a group's single fits), where the least
/// determined directions of a correlated problem have eigenvalues of 1e-5 of the diagonal or
/// less: the textbook 1e-3 damps them by over 90 % and, falling by 3× per accepted step, costs a
/// handful of crawling iterations (the bundled campaign: 336 accepted steps at 1e-3, 246 at 1e-5,
/// the same minima). Starting too low is cheap: a rejected trial is one simulation, while an
/// accepted step also costs a Jacobian (about 4× as much), and ν doubles the damping until a
/// step is accepted.
const LAMBDA_START: f64 = 1e-5;
/// Damping beyond which no useful step exists: the solver has stalled.
const LAMBDA_MAX: f64 = 1e16;
/// Floor of the Marquardt scaling relative to its largest entry (keeps D positive definite when a
/// parameter has no influence at the current point).
const SCALE_FLOOR: f64 = 1e-14;

/// Accepted iterations over which a fit must make relative χ² progress (see
/// [`NO_PROGRESS_RELATIVE`]).
pub const NO_PROGRESS_ITERATIONS: usize = 5;
/// Relative χ² reduction over [`NO_PROGRESS_ITERATIONS`] below which a fit that is still far from
/// describing the data (χ²_ν above [`HOPELESS_REDUCED_CHI2`]) is stopped: it crawls in a wrong
/// basin (e.g. an aliased arm of the start) and would spend its whole iteration budget there.
pub const NO_PROGRESS_RELATIVE: f64 = 1e-3;
/// χ²_ν above which a crawling fit is hopeless: 3 is beyond 10σ of the χ²_ν sampling scatter
/// (`√(2/ν)`) for ν ≥ 10, so a fit near its true minimum is never stopped by this test.
pub const HOPELESS_REDUCED_CHI2: f64 = 3.0;

/// Gauss–Newton-predicted χ² reduction, in units of χ²_ν (i.e. of the scaled σ's: one unit moves
/// the parameters by about one scaled σ), below which a crawling fit is taken to be near its own
/// minimum rather than stuck in a wrong basin: the no-progress test then leaves it to converge.
pub const NO_PROGRESS_PREDICTED: f64 = 1.0;

/// Gauss–Newton-predicted χ² reduction, in units of χ²_ν, below which a stalled fit (no damping
/// finds a lower χ²) is at its minimum: 0.01 is a parameter offset of ~0.1 scaled σ along the
/// least determined direction.
pub const STALL_NEGLIGIBLE: f64 = 1e-2;

/// How the LM run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LmOutcome {
    /// χ² change and predicted reduction below tolerance.
    Converged,
    /// Iteration limit.
    MaxIterations,
    /// λ grew past its limit without an acceptable step.
    Stalled,
    /// The model failed at the starting point.
    SimulationFailed,
    /// No relative χ² progress over [`NO_PROGRESS_ITERATIONS`] while χ²_ν stayed above
    /// [`HOPELESS_REDUCED_CHI2`].
    NoProgress,
    /// The wall-clock budget (`settings.time_limit_s`) ran out.
    TimeLimit,
    /// A raced start candidate fell too far behind the best one ([`Abandon`]).
    Abandoned,
}

/// When a raced run gives up (a start candidate racing the best one found so far): after at least
/// `after_iterations` accepted steps, its χ² is more than `ratio` × `best_chi2`, and even going on
/// at its last step's rate of progress, `χ²_k (χ²_k/χ²_{k−1})^(budget − k)`, it would not get
/// below `best_chi2` within its `budget` of iterations.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Abandon {
    /// Accepted steps before the test applies.
    pub after_iterations: usize,
    /// The χ² to beat.
    pub best_chi2: f64,
    /// How many times `best_chi2` a run may be and still go on regardless of its progress.
    pub ratio: f64,
    /// The run's iteration budget.
    pub budget: usize,
    /// Integration steps ([`FitProblem::cost`]) after which a run still `ratio` times behind
    /// gives up, whatever its progress.
    pub max_cost: Option<usize>,
    /// A tighter budget for a run that is very far behind: `(far_ratio, steps)`, the run gives up
    /// once it has spent `steps` while still more than `far_ratio` × `best_chi2`.
    pub far: Option<(f64, usize)>,
}

impl Abandon {
    /// Whether a run whose χ² history (start first, one record per accepted step) ends at
    /// `chi2` gives up.
    pub fn gives_up(&self, history: &[IterationRecord], chi2: f64) -> bool {
        let k = history.len().saturating_sub(1);
        // (A NaN χ² is not behind: the solver's own tests handle a failed model.)
        let behind = chi2 > self.ratio * self.best_chi2;
        k >= self.after_iterations.max(1) && behind && self.hopeless(history, chi2, k)
    }

    /// Whether a run that has spent `cost` integration steps, at `chi2`, gives up on its cost.
    pub fn over_budget(&self, chi2: f64, cost: usize) -> bool {
        let far = self
            .far
            .is_some_and(|(r, m)| chi2 > r * self.best_chi2 && cost > m);
        far || (chi2 > self.ratio * self.best_chi2 && self.max_cost.is_some_and(|m| cost > m))
    }

    fn hopeless(&self, history: &[IterationRecord], chi2: f64, k: usize) -> bool {
        let rate = (chi2 / history[k - 1].chi2).clamp(0.0, 1.0);
        let projected = chi2 * rate.powi(self.budget.saturating_sub(k) as i32);
        projected > self.best_chi2
    }
}

/// The bounded LM solver (an argmin [`Solver`]).
#[derive(Debug, Clone)]
pub struct BoundedLm {
    /// Stop when an accepted step lowers χ² by less than this and predicts less.
    pub chi2_tolerance: f64,
    /// Relative tolerance: the effective one is `max(chi2_tolerance, relative_tolerance·χ²)` (0 for
    /// a final fit; a staged start needs only to come near its minimum).
    pub relative_tolerance: f64,
    lambda: f64,
    nu: f64,
    lin: Option<Linearisation>,
    /// χ² after each iteration.
    pub history: Vec<IterationRecord>,
    /// Set when the run ends for a solver reason.
    pub outcome: Option<LmOutcome>,
    /// Linearisation at the final point.
    pub final_lin: Option<Linearisation>,
    /// Stop with [`LmOutcome::TimeLimit`] once this instant has passed.
    pub deadline: Option<Instant>,
    /// Add the geodesic acceleration to each step ([`geodesic_step`]).
    pub geodesic: bool,
    /// Stop with [`LmOutcome::Abandoned`] when this test fails.
    pub abandon: Option<Abandon>,
}

impl BoundedLm {
    /// A solver with this χ² tolerance.
    pub fn new(chi2_tolerance: f64) -> Self {
        BoundedLm {
            chi2_tolerance,
            relative_tolerance: 0.0,
            lambda: LAMBDA_START,
            nu: 2.0,
            lin: None,
            history: vec![],
            outcome: None,
            final_lin: None,
            deadline: None,
            geodesic: true,
            abandon: None,
        }
    }
}

/// Solve the damped, bounded step QP. Returns `None` when clarabel fails.
pub(super) fn qp_step(
    problem: &FitProblem,
    p: &[f64],
    ne: &NormalEquations,
    lambda: f64,
    scale: &[f64],
) -> Option<Vec<f64>> {
    // A multiple fit: by Schur complement on the shared block (crate::fit::core::schur); the dense QP
    // only if that fails.
    let dense;
    let (h, g): (&DMatrix<f64>, &[f64]) = match ne {
        NormalEquations::Dense { h, g } => (h, g),
        NormalEquations::Arrow(a) => {
            if let Some(d) = a.step(problem, p, lambda, scale) {
                return Some(d);
            }
            dense = a.dense();
            (&dense.0, &dense.1)
        }
    };
    // The damped matrix, then the same bounded step as a group's shared block (Cholesky when
    // nothing bounds the step, clarabel otherwise).
    let n = p.len();
    let mut a = h.clone();
    for (i, s) in scale.iter().enumerate() {
        a[(i, i)] += lambda * s;
    }
    let all: Vec<usize> = (0..n).collect();
    let d = bounded_step(
        &problem.params,
        &problem.constraints,
        p,
        &all,
        &a,
        &DVector::from_column_slice(g),
    )?;
    Some(d.iter().copied().collect())
}

/// Damping of the "undamped" step used in the convergence test: small enough to be Gauss–Newton,
/// large enough to keep the QP strictly convex when JᵀJ is singular.
const GN_LAMBDA: f64 = 1e-10;

/// χ² reduction predicted by the bounded Gauss–Newton step `−(2gᵀd + dᵀHd)` (∞ if it fails).
fn gauss_newton_prediction(
    problem: &FitProblem,
    p: &[f64],
    ne: &NormalEquations,
    scale: &[f64],
) -> f64 {
    let Some(d) = qp_step(problem, p, ne, GN_LAMBDA, scale) else {
        return f64::INFINITY;
    };
    ne.predicted_reduction(&d)
}

/// Finite-difference step (relative to the velocity `v`) of the second directional derivative in
/// [`geodesic_step`]: Transtrum & Sethna's h = 0.1 (it only needs the curvature to ~10 %).
const GEODESIC_H: f64 = 0.1;
/// Largest ratio `2‖a‖/‖v‖` (Marquardt-scaled norms) at which the acceleration is kept: beyond it
/// the second-order model is not trusted (Transtrum & Sethna's α = 0.75).
const GEODESIC_ALPHA: f64 = 0.75;

/// The LM step `v` plus half its geodesic acceleration `a = −(JᵀJ + λD)⁻¹ Jᵀ r''_v`, with the
/// second directional derivative `r''_v ≈ (2/h)[(r(p + hv) − r(p))/h − Jv]` from one extra
/// residual evaluation (Transtrum & Sethna, "Improvements to the Levenberg–Marquardt algorithm
/// for nonlinear least-squares minimization", arXiv:1201.5885, 2012, eq. 14–15 and §4). It bends
/// the step along curved valleys — the oscillation phase of a shot makes χ² strongly curved in the
/// nonlinear static and damping terms — so fewer iterations reach the minimum. `a` is solved as a
/// bounded step from `p + v`, so `p + v + a/2` stays feasible (the feasible set is convex). Returns
/// `v` unchanged when the acceleration is not trusted or cannot be computed.
fn geodesic_step(
    problem: &FitProblem,
    p: &[f64],
    lin: &Linearisation,
    ne: &NormalEquations,
    v: Vec<f64>,
    lambda: f64,
    scale: &[f64],
) -> Vec<f64> {
    let probe: Vec<f64> = p.iter().zip(&v).map(|(a, b)| a + GEODESIC_H * b).collect();
    let probed = match problem.has_table() {
        true => problem.evaluate_on(&probe, &lin.records).map(|e| e.r),
        false => problem.residuals(&probe),
    };
    let Ok(r_h) = probed else {
        return v;
    };
    if r_h.len() != lin.r.len() {
        return v;
    }
    let n = p.len();
    let mut g2 = vec![0.0; n];
    let mut row0 = 0;
    for (cols, j) in &lin.blocks {
        for i in 0..j.nrows() {
            let jv: f64 = cols
                .iter()
                .enumerate()
                .map(|(a, &c)| j[(i, a)] * v[c])
                .sum();
            let k = row0 + i;
            let rpp = 2.0 / GEODESIC_H * ((r_h[k] - lin.r[k]) / GEODESIC_H - jv);
            for (a, &c) in cols.iter().enumerate() {
                g2[c] += j[(i, a)] * rpp;
            }
        }
        row0 += j.nrows();
    }
    let pv: Vec<f64> = p.iter().zip(&v).map(|(a, b)| a + b).collect();
    let Some(acc) = qp_step(problem, &pv, &ne.with_gradient(&g2), lambda, scale) else {
        return v;
    };
    let norm = |x: &[f64]| -> f64 {
        x.iter()
            .zip(scale)
            .map(|(a, d)| a * a * d)
            .sum::<f64>()
            .sqrt()
    };
    let (na, nv) = (norm(&acc), norm(&v));
    // NaN norms fail the comparison and keep v.
    if na.is_nan() || nv.is_nan() || 2.0 * na > GEODESIC_ALPHA * nv {
        return v;
    }
    v.iter().zip(&acc).map(|(a, b)| a + 0.5 * b).collect()
}

/// The trial point's χ² and, when it lowers χ² from `chi2`, the evaluation it is accepted with.
/// With a table the trial is evaluated on the current point's mesh (a smooth function of the
/// parameters, consistent with the Jacobian, module page); once it lowers χ² there it is simulated
/// afresh (its own adaptive mesh), and rejected after all when the decrease is not there afresh and
/// the two differ by more than the tolerance `tol` (the mesh was too coarse for the step: a
/// smaller one follows). Without a table the trial's own simulation is both.
fn trial_evaluation(
    fp: &FitProblem,
    trial: &[f64],
    lin: &Linearisation,
    chi2: f64,
    tol: f64,
) -> (f64, Option<crate::fit::core::problem::Evaluation>) {
    let frozen = fp.has_table();
    let eval = match frozen {
        true => fp.evaluate_on(trial, &lin.records),
        false => fp.evaluate(trial),
    }
    .ok();
    let new_chi2 = eval.as_ref().map_or(f64::INFINITY, |e| e.chi2());
    if !(new_chi2.is_finite() && new_chi2 < chi2) {
        return (new_chi2, None);
    }
    if !frozen {
        return (new_chi2, eval);
    }
    let fresh = fp.evaluate(trial).ok();
    let fresh_chi2 = fresh.as_ref().map_or(f64::INFINITY, |e| e.chi2());
    let spurious = fresh_chi2 > chi2 && (fresh_chi2 - new_chi2).abs() > tol;
    (new_chi2, fresh.filter(|_| !spurious))
}

/// Project a point into the bounds (the QP can leave a point a hair outside by its tolerance).
fn clamp(problem: &FitProblem, p: &mut [f64]) {
    for (v, prm) in p.iter_mut().zip(&problem.params) {
        *v = v.clamp(prm.lower, prm.upper);
    }
}

impl Solver<FitProblem, LmState> for BoundedLm {
    fn name(&self) -> &str {
        "bounded Levenberg–Marquardt (clarabel QP steps)"
    }

    fn init(
        &mut self,
        problem: &mut Problem<FitProblem>,
        state: LmState,
    ) -> Result<(LmState, Option<KV>), argmin::core::Error> {
        let fp = problem
            .problem
            .as_ref()
            .ok_or_else(|| argmin::core::Error::msg("no problem"))?;
        let mut p = state
            .get_param()
            .cloned()
            .ok_or_else(|| argmin::core::Error::msg("no start"))?;
        clamp(fp, &mut p);
        match fp.linearise(&p) {
            Ok(lin) => {
                let c = lin.chi2();
                self.lin = Some(lin);
                self.history.push(IterationRecord {
                    iteration: 0,
                    chi2: c,
                    lambda: self.lambda,
                });
                Ok((state.param(p).cost(c), None))
            }
            Err(_) => {
                self.outcome = Some(LmOutcome::SimulationFailed);
                Ok((state.param(p).cost(f64::INFINITY), None))
            }
        }
    }

    fn next_iter(
        &mut self,
        problem: &mut Problem<FitProblem>,
        state: LmState,
    ) -> Result<(LmState, Option<KV>), argmin::core::Error> {
        let fp = problem
            .problem
            .as_ref()
            .ok_or_else(|| argmin::core::Error::msg("no problem"))?;
        let p = state
            .get_param()
            .cloned()
            .ok_or_else(|| argmin::core::Error::msg("no param"))?;
        let Some(lin) = self.lin.take() else {
            return Ok((state, None));
        };
        if self.deadline.is_some_and(|d| Instant::now() > d) {
            self.outcome = Some(LmOutcome::TimeLimit);
            self.final_lin = Some(lin);
            return Ok((state, None));
        }
        let n = p.len();
        let chi2 = lin.chi2();
        if let Some(a) = self.abandon {
            if a.gives_up(&self.history, chi2) || a.over_budget(chi2, fp.cost_so_far()) {
                self.outcome = Some(LmOutcome::Abandoned);
                self.final_lin = Some(lin);
                return Ok((state, None));
            }
        }
        let dof = fp.n_residuals().saturating_sub(n).max(1) as f64;
        // The tolerance is in units of the *scaled* σ: a misfitting model (χ²_ν ≫ 1) reports σ's
        // scaled by √χ²_ν, so the same fraction of them is a Δχ² larger by χ²_ν. Without the
        // scaling a poor model's fit never meets an absolute 1e-6 (the integrator's own noise in
        // a χ² of 10⁴ is larger) and ends at the iteration limit at its minimum.
        let tol = (self.chi2_tolerance * (chi2 / dof).max(1.0)).max(self.relative_tolerance * chi2);
        let ne = NormalEquations::new(fp, &lin);
        let diag = ne.diagonal();
        let dmax = diag.iter().copied().fold(0.0, f64::max).max(1e-300);
        let scale: Vec<f64> = diag.iter().map(|v| v.max(SCALE_FLOOR * dmax)).collect();
        let it = Iterate {
            fp,
            p: &p,
            ne,
            scale,
            chi2,
            tol,
            dof,
        };
        loop {
            if let Some(a) = self.abandon {
                // Rejected trials cost simulations too: a raced run stops within its budget.
                if a.over_budget(chi2, fp.cost_so_far()) {
                    self.outcome = Some(LmOutcome::Abandoned);
                    self.final_lin = Some(lin);
                    return Ok((state, None));
                }
            }
            if self.lambda > LAMBDA_MAX {
                self.outcome = Some(self.stalled(&it));
                self.final_lin = Some(lin);
                return Ok((state, None));
            }
            let Some(d) = qp_step(fp, &p, &it.ne, self.lambda, &it.scale) else {
                self.lambda *= self.nu;
                self.nu *= 2.0;
                continue;
            };
            let d = if self.geodesic {
                geodesic_step(fp, &p, &lin, &it.ne, d, self.lambda, &it.scale)
            } else {
                d
            };
            // Predicted χ² reduction of the Gauss–Newton model: −(2gᵀd + dᵀHd).
            let pred = it.ne.predicted_reduction(&d);
            let mut trial: Vec<f64> = p.iter().zip(&d).map(|(a, b)| a + b).collect();
            clamp(fp, &mut trial);
            let (new_chi2, fresh) = trial_evaluation(fp, &trial, &lin, chi2, it.tol);
            let actual = chi2 - new_chi2;
            if fresh.is_some() {
                let step = Trial {
                    p: trial,
                    eval: fresh,
                    chi2: new_chi2,
                    pred,
                };
                let number = state.get_iter() as usize + 1;
                return Ok(match self.accept(&it, step, number) {
                    Some((trial, c)) => (state.param(trial).cost(c), None),
                    None => (state, None),
                });
            }
            // A rejected step that the model says is negligible: we are at the minimum.
            if pred.abs() < tol
                && actual.abs() < 10.0 * tol
                && gauss_newton_prediction(fp, &p, &it.ne, &it.scale) < 10.0 * tol
            {
                self.outcome = Some(LmOutcome::Converged);
                self.final_lin = Some(lin);
                return Ok((state, None));
            }
            self.lambda *= self.nu;
            self.nu *= 2.0;
        }
    }

    fn terminate(&mut self, _state: &LmState) -> TerminationStatus {
        match self.outcome {
            Some(LmOutcome::Converged) => {
                TerminationStatus::Terminated(TerminationReason::SolverConverged)
            }
            Some(o) => {
                TerminationStatus::Terminated(TerminationReason::SolverExit(format!("{o:?}")))
            }
            None => TerminationStatus::NotTerminated,
        }
    }
}

/// What the trial steps of one iteration share: the problem, the current point and its normal
/// equations with Marquardt's scaling, χ² there, the iteration's tolerance and the degrees of
/// freedom.
struct Iterate<'a> {
    fp: &'a FitProblem,
    p: &'a [f64],
    ne: NormalEquations,
    scale: Vec<f64>,
    chi2: f64,
    tol: f64,
    dof: f64,
}

/// A trial point that lowers χ², with the simulation that showed it and the reduction the
/// Gauss–Newton model predicted.
struct Trial {
    p: Vec<f64>,
    eval: Option<crate::fit::core::problem::Evaluation>,
    chi2: f64,
    pred: f64,
}

impl BoundedLm {
    /// No step lowers χ² (λ beyond [`LAMBDA_MAX`]). At a minimum whose quadratic model is poor (a
    /// flat, curved valley) the convergence test of an accepted step can miss; when the undamped
    /// step promises less than [`STALL_NEGLIGIBLE`] scaled units of χ², or the last accepted steps
    /// did not move χ² beyond the tolerance, the point is the minimum to within a small fraction
    /// of a scaled σ and the fit has converged; else it stalled.
    fn stalled(&self, it: &Iterate) -> LmOutcome {
        let k = self.history.len();
        let flat = k > NO_PROGRESS_ITERATIONS
            && self.history[k - 1 - NO_PROGRESS_ITERATIONS].chi2 - it.chi2 < it.tol;
        let negligible = gauss_newton_prediction(it.fp, it.p, &it.ne, &it.scale)
            < STALL_NEGLIGIBLE * (it.chi2 / it.dof).max(1.0);
        if flat || negligible {
            LmOutcome::Converged
        } else {
            LmOutcome::Stalled
        }
    }

    /// Accept a trial that lowers χ² as iteration `number`: Nielsen's λ update, the record, the
    /// convergence and no-progress tests, and the exact linearisation there. The new point and
    /// its χ², or `None` when the model cannot be differentiated there (the run ends).
    fn accept(&mut self, it: &Iterate, trial: Trial, number: usize) -> Option<(Vec<f64>, f64)> {
        let Trial {
            p: trial,
            eval: trial_eval,
            chi2: new_chi2,
            pred,
        } = trial;
        let (fp, tol, dof) = (it.fp, it.tol, it.dof);
        let actual = it.chi2 - new_chi2;
        // The point's χ² is that of its own (fresh) simulation.
        let new_chi2 = trial_eval.as_ref().map_or(new_chi2, |e| e.chi2());
        let rho = if pred > 0.0 { actual / pred } else { 1.0 };
        self.lambda *= (1.0 - (2.0 * rho - 1.0).powi(3)).max(1.0 / 3.0);
        self.nu = 2.0;
        self.lambda = self.lambda.max(1e-12);
        self.history.push(IterationRecord {
            iteration: number,
            chi2: new_chi2,
            lambda: self.lambda,
        });
        // A small change with heavy damping can be a crawl along a narrow valley, not the
        // minimum: converge only when the undamped (bounded Gauss–Newton) step from here
        // also predicts a negligible reduction.
        // The undamped prediction costs a step solve: computed only when a test needs it.
        let gn = std::cell::OnceCell::new();
        let gn = || *gn.get_or_init(|| gauss_newton_prediction(fp, it.p, &it.ne, &it.scale));
        if actual < tol && pred.abs() < 10.0 * tol && gn() < 10.0 * tol {
            self.outcome = Some(LmOutcome::Converged);
        }
        let k = self.history.len();
        // A crawl at the minimum: the last accepted steps together lowered χ² (each point's
        // own, on its own mesh) by less than the tolerance, while the undamped step still
        // promises more — a flat, curved valley whose quadratic model is poor, as when no
        // damping finds a lower χ² at all ([`BoundedLm::stalled`]). Going on would only crawl.
        if self.outcome.is_none()
            && k > NO_PROGRESS_ITERATIONS
            && self.history[k - 1 - NO_PROGRESS_ITERATIONS].chi2 - new_chi2 < tol
        {
            self.outcome = Some(LmOutcome::Converged);
        }
        // A crawl, not a slow approach: the undamped step still promises more than
        // NO_PROGRESS_PREDICTED scaled units of χ² that the steps do not deliver. A poor
        // model near its own (poor) minimum promises little and is left to converge.
        if self.outcome.is_none()
            && k > NO_PROGRESS_ITERATIONS
            && new_chi2 / dof > HOPELESS_REDUCED_CHI2
        {
            let old = self.history[k - 1 - NO_PROGRESS_ITERATIONS].chi2;
            if (old - new_chi2) < NO_PROGRESS_RELATIVE * old
                && gn() > NO_PROGRESS_PREDICTED * (new_chi2 / dof)
            {
                self.outcome = Some(LmOutcome::NoProgress);
            }
        }
        let Some(eval) = trial_eval else {
            self.outcome = Some(LmOutcome::SimulationFailed);
            return None;
        };
        match fp.linearise_at(&trial, eval) {
            Ok(l) => self.lin = Some(l),
            Err(_) => {
                self.outcome = Some(LmOutcome::SimulationFailed);
                return None;
            }
        }
        if self.outcome.is_some() {
            self.final_lin = self.lin.clone();
        }
        Some((trial, new_chi2))
    }
}

/// Result of [`solve`].
#[derive(Debug, Clone)]
pub struct LmRun {
    /// Final parameters.
    pub p: Vec<f64>,
    /// How it ended.
    pub outcome: LmOutcome,
    /// Iterations taken.
    pub iterations: usize,
    /// χ² history.
    pub history: Vec<IterationRecord>,
    /// Linearisation at `p` (None if the model failed there).
    pub lin: Option<Linearisation>,
}

/// What a run of the solver may do: its budget, its tolerances, and when it gives up.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolveOptions {
    /// Most iterations.
    pub max_iterations: usize,
    /// Absolute χ² tolerance (in scaled units: [`BoundedLm::chi2_tolerance`]).
    pub chi2_tolerance: f64,
    /// Relative χ² tolerance ([`BoundedLm::relative_tolerance`]; 0 for a final fit).
    pub relative_tolerance: f64,
    /// Stop at this instant ([`LmOutcome::TimeLimit`]).
    pub deadline: Option<Instant>,
    /// Give up when far behind ([`LmOutcome::Abandoned`]).
    pub abandon: Option<Abandon>,
}

impl SolveOptions {
    /// A final fit: `max_iterations` at `chi2_tolerance`, no relative tolerance, no deadline.
    pub fn new(max_iterations: usize, chi2_tolerance: f64) -> Self {
        SolveOptions {
            max_iterations,
            chi2_tolerance,
            relative_tolerance: 0.0,
            deadline: None,
            abandon: None,
        }
    }

    /// The same with a relative tolerance.
    pub fn relative(self, relative_tolerance: f64) -> Self {
        SolveOptions {
            relative_tolerance,
            ..self
        }
    }

    /// The same with a deadline.
    pub fn until(self, deadline: Option<Instant>) -> Self {
        SolveOptions { deadline, ..self }
    }

    /// The same, raced: it gives up as `abandon` says.
    pub fn raced(self, abandon: Option<Abandon>) -> Self {
        SolveOptions { abandon, ..self }
    }
}

/// Run bounded LM from `p0` as `options` say.
pub fn solve(problem: &FitProblem, p0: Vec<f64>, options: &SolveOptions) -> LmRun {
    let mut solver = BoundedLm::new(options.chi2_tolerance);
    solver.relative_tolerance = options.relative_tolerance;
    solver.deadline = options.deadline;
    solver.abandon = options.abandon;
    let res = Executor::new(problem.clone(), solver)
        .configure(|s| s.param(p0.clone()).max_iters(options.max_iterations as u64))
        .timer(false)
        .run();
    match res {
        Ok(r) => {
            let iterations = r.state.get_iter() as usize;
            let p = r.state.get_param().cloned().unwrap_or(p0);
            let s = r.solver;
            let outcome = s.outcome.unwrap_or(LmOutcome::MaxIterations);
            let lin = s.final_lin.or(s.lin);
            LmRun {
                p,
                outcome,
                iterations,
                history: s.history,
                lin,
            }
        }
        Err(_) => LmRun {
            p: p0,
            outcome: LmOutcome::SimulationFailed,
            iterations: 0,
            history: vec![],
            lin: None,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn history(chi2: &[f64]) -> Vec<IterationRecord> {
        chi2.iter()
            .enumerate()
            .map(|(iteration, &chi2)| IterationRecord {
                iteration,
                chi2,
                lambda: 1e-5,
            })
            .collect()
    }

    /// A crawler far behind gives up; a run that plunges, or is near the best, or has not made its
    /// steps yet, goes on.
    #[test]
    fn abandon_gives_up_only_on_a_hopeless_crawl() {
        let a = Abandon {
            after_iterations: 2,
            best_chi2: 200.0,
            ratio: 10.0,
            budget: 8,
            max_cost: Some(1000),
            far: Some((1000.0, 200)),
        };
        // 15 458 → 12 669 → 11 558: 58× the best, falling 9 % per step.
        let crawl = history(&[15_458.0, 12_669.0, 11_558.0]);
        assert!(a.gives_up(&crawl, 11_558.0));
        // Only one step made: too early to tell.
        assert!(!a.gives_up(&crawl[..2], 12_669.0));
        // Plunging 100× per step: at this rate it passes the best within its budget.
        let plunge = history(&[1e9, 1e7, 1e5]);
        assert!(!a.gives_up(&plunge, 1e5));
        // Within RACE_RATIO of the best, whatever its rate.
        let near = history(&[2_100.0, 1_950.0, 1_900.0]);
        assert!(!a.gives_up(&near, 1_900.0));
        // A run whose χ² rose (rejected steps do not enter the history) is judged at rate 1.
        assert!(a.gives_up(&history(&[5_000.0, 5_000.0, 5_000.0]), 5_000.0));
        // Over its step budget while far behind: gives up; near the best, or within it: goes on.
        assert!(a.over_budget(5_000.0, 1_001));
        assert!(!a.over_budget(5_000.0, 1_000));
        assert!(!a.over_budget(1_900.0, 10_000));
        // Very far behind (> 1000× the best), the tighter budget applies.
        assert!(a.over_budget(300_000.0, 201));
        assert!(!a.over_budget(300_000.0, 200));
        assert!(!a.over_budget(150_000.0, 201));
    }
}
