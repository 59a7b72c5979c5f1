//! Block-arrowhead normal equations of a multiple fit, solved by Schur complement on the shared
//! block.
//!
//! With the parameters split into the shared aerodynamic terms `a` and each shot's own initial
//! state `b`, the Jacobian is block-sparse (a shot's residuals depend on `a` and its own `b`), so
//! `JᵀJ` is block-arrowhead: `H_aa = Σ_b J_aᵀJ_a`, `H_ab = J_aᵀJ_b`, `H_bb = J_bᵀJ_b`. Eliminating
//! every state block (the reduced-camera / Schur-complement trick of bundle adjustment: Triggs,
//! McLauchlan, Hartley & Fitzgibbon, "Bundle adjustment — a modern synthesis", LNCS 1883, 2000,
//! §6.1; Brown, "A solution to a general problem of multiple station analytical
//! stereotriangulation", RCA-MTP 43, 1958) leaves the shared system
//! `S = Σ(H_aa + λD_a) − Σ H_ab (H_bb + λD_b)⁻¹ H_abᵀ`, `g_s = g_a − Σ H_ab (H_bb + λD_b)⁻¹ g_b`,
//! and `d_b = −(H_bb + λD_b)⁻¹ (g_b + H_abᵀ d_a)`. The cost is linear in the number of shots
//! (one ≤ 12 × 12 Cholesky each) instead of cubic in the total parameter count.
//!
//! The bounded LM step is exact on the reduced problem because bounds and linear constraints only
//! ever act on the shared terms (states are unbounded, checked by [`Arrowhead::new`]): minimising
//! the quadratic model over `d_b` for fixed `d_a` is unconstrained, so the QP on `d_a` alone with
//! `P = S`, `q = g_s` has the same solution.
//!
//! The covariance uses the block inverse of `JᵀJ` (Golub & Van Loan, *Matrix Computations*, 4th
//! ed., 2013, §3.2.11 / eq. for the Schur complement):
//! `C_aa = S⁻¹` (at λ = 0), `C_ab = −C_aa H_ab H_bb⁻¹`, `C_bb = H_bb⁻¹ + H_bb⁻¹ H_abᵀ C_aa H_ab H_bb⁻¹`,
//! each inverse taken by [`scaled_inverse`] (the pseudo-inverse treatment of
//! [`crate::fit::core::uncertainty::covariance`]).

use crate::fit::core::problem::{FitProblem, Linearisation, Param, ParamKind};
use crate::fit::core::uncertainty::{scaled_inverse, Covariance};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use nalgebra::{DMatrix, DVector};

/// The normal equations `JᵀJ`, `Jᵀr` of a linearisation: dense, or block-arrowhead for a problem
/// of several blocks sharing terms (see [`Arrowhead`]).
#[derive(Debug, Clone)]
pub enum NormalEquations {
    /// Dense `JᵀJ` (n × n) and `Jᵀr`.
    Dense {
        /// `JᵀJ`.
        h: DMatrix<f64>,
        /// `Jᵀr`.
        g: Vec<f64>,
    },
    /// Block-arrowhead form.
    Arrow(Arrowhead),
}

impl NormalEquations {
    /// The arrowhead form when the problem has more than one block and the structure allows the
    /// exact elimination ([`Arrowhead::new`]), the dense form otherwise.
    pub fn new(problem: &FitProblem, lin: &Linearisation) -> Self {
        if problem.blocks.len() > 1 {
            if let Some(a) = Arrowhead::new(problem, lin) {
                return NormalEquations::Arrow(a);
            }
        }
        let (h, g) = lin.normal_equations(problem.n_params());
        NormalEquations::Dense { h, g }
    }

    /// The same `JᵀJ` with the gradient `Jᵀr` replaced by `g` (full parameter order): the
    /// geodesic acceleration solves the damped system again for another right-hand side.
    pub fn with_gradient(&self, g: &[f64]) -> Self {
        match self {
            NormalEquations::Dense { h, .. } => NormalEquations::Dense {
                h: h.clone(),
                g: g.to_vec(),
            },
            NormalEquations::Arrow(a) => {
                let mut a = a.clone();
                a.ga = DVector::from_iterator(a.shared.len(), a.shared.iter().map(|&i| g[i]));
                a.gb = a
                    .own
                    .iter()
                    .map(|own| DVector::from_iterator(own.len(), own.iter().map(|&i| g[i])))
                    .collect();
                NormalEquations::Arrow(a)
            }
        }
    }

    /// The diagonal of `JᵀJ` (the Marquardt scaling before its floor).
    pub fn diagonal(&self) -> Vec<f64> {
        match self {
            NormalEquations::Dense { h, .. } => h.diagonal().iter().copied().collect(),
            NormalEquations::Arrow(a) => a.diagonal(),
        }
    }

    /// χ² reduction predicted by the Gauss–Newton model for step `d`: `−(2gᵀd + dᵀHd)`.
    pub fn predicted_reduction(&self, d: &[f64]) -> f64 {
        match self {
            NormalEquations::Dense { h, g } => {
                let hd = h * DVector::from_column_slice(d);
                -(2.0 * d.iter().zip(g).map(|(a, b)| a * b).sum::<f64>()
                    + d.iter().zip(hd.iter()).map(|(a, b)| a * b).sum::<f64>())
            }
            NormalEquations::Arrow(a) => a.predicted_reduction(d),
        }
    }
}

/// Block-arrowhead `JᵀJ` and `Jᵀr`: the shared block, and per shot block its coupling and own
/// block. Local orders are ascending parameter indices.
#[derive(Debug, Clone)]
pub struct Arrowhead {
    /// Total parameter count.
    pub n: usize,
    /// Parameter indices of the shared terms.
    pub shared: Vec<usize>,
    /// Per block: parameter indices of its own (state) parameters.
    pub own: Vec<Vec<usize>>,
    /// `Σ_b J_aᵀJ_a` (n_a × n_a).
    pub haa: DMatrix<f64>,
    /// Per block: `J_aᵀJ_b` (n_a × n_b).
    pub hab: Vec<DMatrix<f64>>,
    /// Per block: `J_bᵀJ_b` (n_b × n_b).
    pub hbb: Vec<DMatrix<f64>>,
    /// `Σ_b J_aᵀr_b`.
    pub ga: DVector<f64>,
    /// Per block: `J_bᵀr_b`.
    pub gb: Vec<DVector<f64>>,
}

const NONE: usize = usize::MAX;

/// Linear constraints `Σ w_j p_j ≤ le` (as [`FitProblem::constraints`]).
pub type Constraints = [(Vec<(usize, f64)>, f64)];

impl Arrowhead {
    /// The arrowhead blocks of `lin`, or `None` when the exact Schur elimination does not apply:
    /// a non-shared parameter in two blocks or in none, a bounded non-shared parameter, or a
    /// linear constraint on one.
    pub fn new(problem: &FitProblem, lin: &Linearisation) -> Option<Self> {
        Self::from_parts(&problem.params, &problem.constraints, lin)
    }

    /// [`Arrowhead::new`] from the parameter list and constraints.
    pub fn from_parts(
        params: &[Param],
        constraints: &Constraints,
        lin: &Linearisation,
    ) -> Option<Self> {
        let n = params.len();
        let shared: Vec<usize> = (0..n)
            .filter(|&i| matches!(params[i].kind, ParamKind::Aero(_)))
            .collect();
        let na = shared.len();
        let mut apos = vec![NONE; n];
        for (k, &i) in shared.iter().enumerate() {
            apos[i] = k;
        }
        let mut owner = vec![NONE; n];
        let mut haa = DMatrix::zeros(na, na);
        let mut ga = DVector::zeros(na);
        let (mut own_all, mut hab, mut hbb, mut gb) = (vec![], vec![], vec![], vec![]);
        let mut row0 = 0;
        for (b, (cols, j)) in lin.blocks.iter().enumerate() {
            let m = j.nrows();
            let rb = DVector::from_column_slice(lin.r.get(row0..row0 + m)?);
            row0 += m;
            let jtj = j.tr_mul(j);
            let jtr = j.tr_mul(&rb);
            let mut sh: Vec<(usize, usize)> = vec![];
            let mut own: Vec<(usize, usize)> = vec![];
            for (c, &i) in cols.iter().enumerate() {
                if apos[i] != NONE {
                    sh.push((apos[i], c));
                } else {
                    if owner[i] != NONE {
                        return None;
                    }
                    owner[i] = b;
                    own.push((i, c));
                }
            }
            own.sort_unstable();
            for &(pa, ca) in &sh {
                ga[pa] += jtr[ca];
                for &(pb, cb) in &sh {
                    haa[(pa, pb)] += jtj[(ca, cb)];
                }
            }
            let nb = own.len();
            let mut h_ab = DMatrix::zeros(na, nb);
            for &(pa, ca) in &sh {
                for (k, &(_, cb)) in own.iter().enumerate() {
                    h_ab[(pa, k)] = jtj[(ca, cb)];
                }
            }
            hab.push(h_ab);
            hbb.push(DMatrix::from_fn(nb, nb, |x, y| jtj[(own[x].1, own[y].1)]));
            gb.push(DVector::from_fn(nb, |x, _| jtr[own[x].1]));
            own_all.push(own.into_iter().map(|(i, _)| i).collect::<Vec<_>>());
        }
        let exact = (0..n).all(|i| {
            apos[i] != NONE
                || (owner[i] != NONE
                    && params[i].lower == f64::NEG_INFINITY
                    && params[i].upper == f64::INFINITY)
        }) && constraints
            .iter()
            .all(|(terms, _)| terms.iter().all(|&(k, _)| apos[k] != NONE));
        exact.then_some(Arrowhead {
            n,
            shared,
            own: own_all,
            haa,
            hab,
            hbb,
            ga,
            gb,
        })
    }

    /// Diagonal of `JᵀJ`, indexed by parameter.
    pub fn diagonal(&self) -> Vec<f64> {
        let mut d = vec![0.0; self.n];
        for (k, &i) in self.shared.iter().enumerate() {
            d[i] = self.haa[(k, k)];
        }
        for (own, h) in self.own.iter().zip(&self.hbb) {
            for (k, &i) in own.iter().enumerate() {
                d[i] = h[(k, k)];
            }
        }
        d
    }

    /// The dense `JᵀJ` and `Jᵀr` (for a fallback and for tests).
    pub fn dense(&self) -> (DMatrix<f64>, Vec<f64>) {
        let mut h = DMatrix::zeros(self.n, self.n);
        let mut g = vec![0.0; self.n];
        for (x, &i) in self.shared.iter().enumerate() {
            g[i] = self.ga[x];
            for (y, &j) in self.shared.iter().enumerate() {
                h[(i, j)] = self.haa[(x, y)];
            }
        }
        for b in 0..self.own.len() {
            for (x, &i) in self.own[b].iter().enumerate() {
                g[i] = self.gb[b][x];
                for (y, &j) in self.own[b].iter().enumerate() {
                    h[(i, j)] = self.hbb[b][(x, y)];
                }
                for (y, &j) in self.shared.iter().enumerate() {
                    h[(j, i)] = self.hab[b][(y, x)];
                    h[(i, j)] = self.hab[b][(y, x)];
                }
            }
        }
        (h, g)
    }

    fn gather(idx: &[usize], d: &[f64]) -> DVector<f64> {
        DVector::from_iterator(idx.len(), idx.iter().map(|&i| d[i]))
    }

    /// χ² reduction predicted by the Gauss–Newton model for step `d`: `−(2gᵀd + dᵀHd)`, block by
    /// block.
    pub fn predicted_reduction(&self, d: &[f64]) -> f64 {
        let da = Self::gather(&self.shared, d);
        let mut quad = da.dot(&(&self.haa * &da));
        let mut lin = self.ga.dot(&da);
        for b in 0..self.own.len() {
            let db = Self::gather(&self.own[b], d);
            quad += 2.0 * da.dot(&(&self.hab[b] * &db)) + db.dot(&(&self.hbb[b] * &db));
            lin += self.gb[b].dot(&db);
        }
        -(2.0 * lin + quad)
    }

    /// The bounded damped step `min ½dᵀ(JᵀJ + λ diag(scale))d + (Jᵀr)ᵀd` subject to the problem's
    /// bounds and linear constraints at `p`, by elimination of the state blocks. `None` when a
    /// damped state block is not positive definite or the reduced QP fails.
    pub fn step(
        &self,
        problem: &FitProblem,
        p: &[f64],
        lambda: f64,
        scale: &[f64],
    ) -> Option<Vec<f64>> {
        self.step_with(&problem.params, &problem.constraints, p, lambda, scale)
    }

    /// [`Arrowhead::step`] with the parameter list and constraints.
    pub fn step_with(
        &self,
        params: &[Param],
        constraints: &Constraints,
        p: &[f64],
        lambda: f64,
        scale: &[f64],
    ) -> Option<Vec<f64>> {
        let na = self.shared.len();
        let mut s = self.haa.clone();
        for (k, &i) in self.shared.iter().enumerate() {
            s[(k, k)] += lambda * scale[i];
        }
        let mut gs = self.ga.clone();
        let mut elim = Vec::with_capacity(self.own.len());
        for b in 0..self.own.len() {
            let mut m = self.hbb[b].clone();
            for (k, &i) in self.own[b].iter().enumerate() {
                m[(k, k)] += lambda * scale[i];
            }
            let ch = m.cholesky()?;
            let kb = ch.solve(&self.hab[b].transpose());
            let kg = ch.solve(&self.gb[b]);
            s -= &self.hab[b] * &kb;
            gs -= &self.hab[b] * &kg;
            elim.push((kb, kg));
        }
        let s = (&s + s.transpose()) * 0.5;
        let da = bounded_step(params, constraints, p, &self.shared, &s, &gs)?;
        let mut d = vec![0.0; self.n];
        for (k, &i) in self.shared.iter().enumerate() {
            d[i] = da[k];
        }
        for (b, (kb, kg)) in elim.iter().enumerate() {
            let db = -(kg + kb * &da);
            for (k, &i) in self.own[b].iter().enumerate() {
                d[i] = db[k];
            }
        }
        debug_assert_eq!(da.len(), na);
        d.iter().all(|v| v.is_finite()).then_some(d)
    }

    /// The blocks of `(JᵀJ)⁻¹` over the shared parameters `keep` (a subset of
    /// [`Arrowhead::shared`], e.g. those not at a bound) and every block's own parameters; the
    /// left-out shared parameters are held (their rows and columns removed, as
    /// [`crate::fit::core::uncertainty::covariance`] does with its index set).
    pub fn covariance(&self, keep: &[usize]) -> ArrowCovariance {
        let sel: Vec<usize> = keep
            .iter()
            .filter_map(|i| self.shared.iter().position(|j| j == i))
            .collect();
        let shared: Vec<usize> = sel.iter().map(|&k| self.shared[k]).collect();
        let na = sel.len();
        let haa = DMatrix::from_fn(na, na, |x, y| self.haa[(sel[x], sel[y])]);
        let hab: Vec<DMatrix<f64>> = self
            .hab
            .iter()
            .map(|h| DMatrix::from_fn(na, h.ncols(), |x, y| h[(sel[x], y)]))
            .collect();
        let mut singular = false;
        let mut weakest_b: Option<Vec<(usize, f64)>> = None;
        let mut s = haa.clone();
        let mut inv_b = Vec::with_capacity(self.own.len());
        let mut w = Vec::with_capacity(self.own.len());
        for ((own, h_bb), h_ab) in self.own.iter().zip(&self.hbb).zip(&hab) {
            let si = scaled_inverse(h_bb);
            if si.singular && weakest_b.is_none() {
                weakest_b = Some(si.weakest.iter().map(|&(k, v)| (own[k], v)).collect());
            }
            singular |= si.singular;
            let wb = h_ab * &si.inv;
            s -= &wb * h_ab.transpose();
            inv_b.push(si.inv);
            w.push(wb);
        }
        let s = (&s + s.transpose()) * 0.5;
        let ss = scaled_inverse(&s);
        let caa = ss.inv.clone();
        let cab: Vec<DMatrix<f64>> = w.iter().map(|wb| -(&caa * wb)).collect();
        let cbb: Vec<DMatrix<f64>> = inv_b
            .iter()
            .zip(&w)
            .map(|(ib, wb)| {
                let c = ib + wb.transpose() * &caa * wb;
                (&c + c.transpose()) * 0.5
            })
            .collect();
        let mut out = ArrowCovariance {
            shared,
            own: self.own.clone(),
            caa,
            cab,
            cbb,
            condition: f64::INFINITY,
            singular: singular || ss.singular,
            weakest: vec![],
        };
        if ss.singular {
            out.weakest = ss
                .weakest
                .iter()
                .map(|&(k, v)| (out.shared[k], v))
                .collect();
        } else if let Some(wb) = weakest_b {
            out.weakest = wb;
        } else {
            let (condition, weakest) = out.condition_of(&haa, &hab, &self.hbb, &inv_b, &w);
            out.condition = condition;
            out.weakest = weakest;
        }
        out
    }
}

/// Lanczos steps at most for an extreme eigenvalue (each costs one block matrix–vector product,
/// linear in the number of shots, and a re-orthogonalisation against the previous vectors).
const LANCZOS_STEPS_MAX: usize = 150;
/// Residual `‖Av − θv‖ / θ` at which the Ritz pair has converged: the eigenvalue error is then of
/// the order of its square over the relative gap, far below the three digits reported.
const LANCZOS_TOLERANCE: f64 = 1e-9;

/// Largest eigenvalue and its eigenvector of the symmetric positive semi-definite operator `op`
/// on `ℝⁿ`, by the Lanczos method with full re-orthogonalisation from a fixed, deterministic start
/// (Golub & Van Loan, *Matrix Computations*, 4th ed., 2013, §10.1 and §10.3.1).
fn largest_eigenpair(n: usize, op: impl Fn(&DVector<f64>) -> DVector<f64>) -> (f64, DVector<f64>) {
    let mut q = DVector::from_fn(n, |i, _| 1.0 + 0.5 * ((i as f64) * 1.7 + 0.3).sin());
    q /= q.norm();
    let mut basis: Vec<DVector<f64>> = vec![];
    let (mut alpha, mut beta): (Vec<f64>, Vec<f64>) = (vec![], vec![]);
    let mut best = (0.0, q.clone());
    for k in 0..LANCZOS_STEPS_MAX.min(n) {
        let mut w = op(&q);
        let a = q.dot(&w);
        basis.push(q.clone());
        alpha.push(a);
        // Full re-orthogonalisation (twice is enough: Giraud et al., Numer. Math. 101, 2005).
        for _ in 0..2 {
            for v in &basis {
                let c = v.dot(&w);
                w.axpy(-c, v, 1.0);
            }
        }
        let b = w.norm();
        let m = k + 1;
        let t = DMatrix::from_fn(m, m, |i, j| {
            if i == j {
                alpha[i]
            } else if i == j + 1 {
                beta[j]
            } else if j == i + 1 {
                beta[i]
            } else {
                0.0
            }
        });
        let eig = nalgebra::SymmetricEigen::new(t);
        let (imax, &theta) = eig
            .eigenvalues
            .iter()
            .enumerate()
            .max_by(|x, y| x.1.total_cmp(y.1))
            .unwrap_or((0, &0.0));
        let s = eig.eigenvectors.column(imax);
        let mut v = DVector::zeros(n);
        for (j, bj) in basis.iter().enumerate() {
            v.axpy(s[j], bj, 1.0);
        }
        best = (theta, v);
        // ‖A y − θ y‖ = |β_k s_k| for the Ritz vector y (G&VL 2013, eq. 10.1.9).
        let residual = (b * s[m - 1]).abs();
        if b <= f64::EPSILON * theta.abs() || residual <= LANCZOS_TOLERANCE * theta.abs() {
            break;
        }
        beta.push(b);
        q = w / b;
    }
    let norm = best.1.norm();
    if norm > 0.0 {
        best.1 /= norm;
    }
    best
}

/// Blocks of the inverse information matrix of a multiple fit ([`Arrowhead::covariance`]), at
/// the stated σ's (Cramér–Rao).
#[derive(Debug, Clone)]
pub struct ArrowCovariance {
    /// Shared parameter indices covered.
    pub shared: Vec<usize>,
    /// Per block: its own parameter indices.
    pub own: Vec<Vec<usize>>,
    /// Shared block `C_aa`.
    pub caa: DMatrix<f64>,
    /// Per block: `C_ab`.
    pub cab: Vec<DMatrix<f64>>,
    /// Per block: `C_bb`.
    pub cbb: Vec<DMatrix<f64>>,
    /// Condition number of the whole scaled information matrix (∞ when singular).
    pub condition: f64,
    /// Whether a direction was left out (of a state block or of the Schur complement).
    pub singular: bool,
    /// The weakest direction as `(parameter index, component)`, largest components first: of
    /// the whole scaled matrix, or of the singular part.
    pub weakest: Vec<(usize, f64)>,
}

impl ArrowCovariance {
    /// Condition number and weakest direction of the whole scaled matrix `D⁻¹HD⁻¹`
    /// (`D = diag(H)^½`), as [`crate::fit::core::uncertainty::covariance`] reports them for a dense matrix:
    /// its largest eigenvalue by the Lanczos method on it, its smallest as the inverse of the
    /// largest of `D H⁻¹ D` (`H⁻¹` applied through the Schur blocks; `inv_b` = `H_bb⁻¹`,
    /// `w` = `H_ab H_bb⁻¹`).
    fn condition_of(
        &self,
        haa: &DMatrix<f64>,
        hab: &[DMatrix<f64>],
        hbb: &[DMatrix<f64>],
        inv_b: &[DMatrix<f64>],
        w: &[DMatrix<f64>],
    ) -> (f64, Vec<(usize, f64)>) {
        let na = self.shared.len();
        let sizes: Vec<usize> = self.own.iter().map(|o| o.len()).collect();
        let n = na + sizes.iter().sum::<usize>();
        let mut dg: Vec<f64> = (0..na).map(|k| haa[(k, k)].max(0.0).sqrt()).collect();
        for h in hbb {
            dg.extend((0..h.nrows()).map(|k| h[(k, k)].max(0.0).sqrt()));
        }
        if n == 0 || dg.contains(&0.0) {
            return (f64::INFINITY, vec![]);
        }
        // Apply a block-arrowhead operator (blocks aa, ab[b], bb[b]) to x.
        let apply = |aa: &DMatrix<f64>,
                     ab: &[DMatrix<f64>],
                     bb: &[DMatrix<f64>],
                     x: &DVector<f64>|
         -> DVector<f64> {
            let xa = x.rows(0, na).into_owned();
            let mut ya = aa * &xa;
            let mut y = DVector::zeros(n);
            let mut off = na;
            for b in 0..sizes.len() {
                let xb = x.rows(off, sizes[b]).into_owned();
                ya += &ab[b] * &xb;
                let yb = ab[b].tr_mul(&xa) + &bb[b] * &xb;
                y.rows_mut(off, sizes[b]).copy_from(&yb);
                off += sizes[b];
            }
            y.rows_mut(0, na).copy_from(&ya);
            y
        };
        let (emax, _) = largest_eigenpair(n, |v| {
            let x = DVector::from_fn(n, |i, _| v[i] / dg[i]);
            let y = apply(haa, hab, hbb, &x);
            DVector::from_fn(n, |i, _| y[i] / dg[i])
        });
        // H⁻¹ is not arrowhead (shots couple through the shared terms): applied by the block
        // solve x_a = C_aa v_a + Σ C_ab v_b, x_b = H_bb⁻¹ v_b − W_bᵀ x_a (W_b = H_ab H_bb⁻¹).
        let solve = |v: &DVector<f64>| -> DVector<f64> {
            let va = v.rows(0, na).into_owned();
            let mut xa = &self.caa * &va;
            let mut off = na;
            for (c_ab, &nb) in self.cab.iter().zip(&sizes) {
                xa += c_ab * v.rows(off, nb);
                off += nb;
            }
            let mut x = DVector::zeros(n);
            x.rows_mut(0, na).copy_from(&xa);
            let mut off = na;
            for b in 0..sizes.len() {
                let xb = &inv_b[b] * v.rows(off, sizes[b]) - w[b].tr_mul(&xa);
                x.rows_mut(off, sizes[b]).copy_from(&xb);
                off += sizes[b];
            }
            x
        };
        let (mu, vmin) = largest_eigenpair(n, |v| {
            let x = DVector::from_fn(n, |i, _| v[i] * dg[i]);
            let y = solve(&x);
            DVector::from_fn(n, |i, _| y[i] * dg[i])
        });
        let condition = if mu > 0.0 { emax * mu } else { f64::INFINITY };
        let index: Vec<usize> = self
            .shared
            .iter()
            .chain(self.own.iter().flatten())
            .copied()
            .collect();
        let mut weakest: Vec<(usize, f64)> = index.into_iter().zip(vmin.iter().copied()).collect();
        weakest.sort_by(|a, b| b.1.abs().total_cmp(&a.1.abs()));
        (condition, weakest)
    }

    fn wrap(
        &self,
        index: Vec<usize>,
        crb: DMatrix<f64>,
        s2: f64,
        weakest: Vec<(usize, f64)>,
    ) -> Covariance {
        let scaled = &crb * s2;
        Covariance {
            index,
            crb,
            scaled,
            condition: self.condition,
            singular: self.singular,
            weakest,
        }
    }

    /// The covariance of the shared terms and block `b`'s own parameters (ascending parameter
    /// order), scaled by `s2`; condition, singularity and weakest direction are the whole
    /// problem's.
    pub fn member(&self, b: usize, s2: f64) -> Covariance {
        let na = self.shared.len();
        let nb = self.own[b].len();
        let mut index: Vec<(usize, usize)> = self
            .shared
            .iter()
            .chain(&self.own[b])
            .copied()
            .enumerate()
            .map(|(k, i)| (i, k))
            .collect();
        index.sort_unstable();
        let local = |k: usize, l: usize| -> f64 {
            match (k < na, l < na) {
                (true, true) => self.caa[(k, l)],
                (true, false) => self.cab[b][(k, l - na)],
                (false, true) => self.cab[b][(l, k - na)],
                (false, false) => self.cbb[b][(k - na, l - na)],
            }
        };
        let m = na + nb;
        let crb = DMatrix::from_fn(m, m, |x, y| local(index[x].1, index[y].1));
        self.wrap(
            index.into_iter().map(|(i, _)| i).collect(),
            crb,
            s2,
            self.weakest.clone(),
        )
    }

    /// The covariance of the shared terms alone, scaled by `s2`.
    pub fn shared_block(&self, s2: f64) -> Covariance {
        self.wrap(
            self.shared.clone(),
            self.caa.clone(),
            s2,
            self.weakest.clone(),
        )
    }
}

/// The bounded step `min ½dᵀSd + g_sᵀd` over the parameters `idx` subject to their bounds and
/// the linear constraints at `p`: Cholesky when nothing bounds the step, clarabel otherwise. The
/// shared block of a group's Schur step, and the dense step of [`crate::fit::core::solver`] (all
/// parameters).
pub(super) fn bounded_step(
    params: &[Param],
    constraints: &Constraints,
    p: &[f64],
    idx: &[usize],
    s: &DMatrix<f64>,
    gs: &DVector<f64>,
) -> Option<DVector<f64>> {
    let na = idx.len();
    if na == 0 {
        return Some(DVector::zeros(0));
    }
    let free = idx
        .iter()
        .all(|&i| params[i].lower == f64::NEG_INFINITY && params[i].upper == f64::INFINITY)
        && constraints.is_empty();
    if free {
        if let Some(ch) = s.clone().cholesky() {
            return Some(-ch.solve(gs));
        }
    }
    let (mut pi, mut pj, mut pv) = (vec![], vec![], vec![]);
    for j in 0..na {
        for i in 0..=j {
            let v = s[(i, j)];
            if v != 0.0 {
                pi.push(i);
                pj.push(j);
                pv.push(v);
            }
        }
    }
    let pm = CscMatrix::new_from_triplets(na, na, pi, pj, pv);
    let (mut ai, mut aj, mut av, mut b) = (vec![], vec![], vec![], vec![]);
    let mut row = 0;
    for (k, &i) in idx.iter().enumerate() {
        let prm = &params[i];
        if prm.upper.is_finite() {
            ai.push(row);
            aj.push(k);
            av.push(1.0);
            b.push(prm.upper - p[i]);
            row += 1;
        }
        if prm.lower.is_finite() {
            ai.push(row);
            aj.push(k);
            av.push(-1.0);
            b.push(p[i] - prm.lower);
            row += 1;
        }
    }
    for (terms, le) in constraints {
        let mut lhs = 0.0;
        for &(i, w) in terms {
            // Every constrained parameter is shared (checked by Arrowhead::new).
            let k = idx.iter().position(|&j| j == i)?;
            ai.push(row);
            aj.push(k);
            av.push(w);
            lhs += w * p[i];
        }
        b.push(le - lhs);
        row += 1;
    }
    let am = CscMatrix::new_from_triplets(row, na, ai, aj, av);
    let cones = if row > 0 {
        vec![SupportedConeT::NonnegativeConeT(row)]
    } else {
        vec![]
    };
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .build()
        .ok()?;
    let q: Vec<f64> = gs.iter().copied().collect();
    let mut solver = DefaultSolver::new(&pm, &q, &am, &b, &cones, settings).ok()?;
    solver.solve();
    match solver.solution.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => {
            let d = DVector::from_column_slice(&solver.solution.x);
            d.iter().all(|v| v.is_finite()).then_some(d)
        }
        _ => None,
    }
}

#[cfg(test)]
mod tests_support {
    use super::*;
    use crate::fit::config::TermKey;
    use crate::fit::core::uncertainty::covariance;

    /// Agreement of the Schur and dense solutions that only rounding separates.
    pub(super) const EXACT_REL: f64 = 1e-9;
    /// Agreement with the dense clarabel QP: both are interior-point solutions to clarabel's
    /// default tolerances (1e-8 on gap and feasibility).
    pub(super) const QP_REL: f64 = 1e-6;

    /// A deterministic pseudo-random stream (xorshift64*), values in [−1, 1).
    pub(super) struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> f64 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            let v = self.0.wrapping_mul(0x2545_f491_4f6c_dd1d);
            (v >> 11) as f64 / (1u64 << 52) as f64 - 1.0
        }
    }

    /// A random arrowhead least-squares problem: `na` shared, `nb` own per block, `blocks`
    /// blocks of `m` rows, columns scaled over decades (as real terms and states are).
    pub(super) fn random_problem(
        na: usize,
        nb: usize,
        blocks: usize,
        m: usize,
    ) -> (Vec<Param>, Linearisation) {
        let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
        let key = TermKey::parse("CN.a1").unwrap();
        let mut params: Vec<Param> = (0..na)
            .map(|k| Param {
                name: format!("a{k}"),
                kind: ParamKind::Aero(key),
                lower: f64::NEG_INFINITY,
                upper: f64::INFINITY,
            })
            .collect();
        let mut lin = Linearisation {
            r: vec![],
            blocks: vec![],
        };
        for b in 0..blocks {
            let mut cols: Vec<usize> = (0..na).collect();
            for index in 0..nb {
                cols.push(params.len());
                params.push(Param {
                    name: format!("s{b}.{index}"),
                    kind: ParamKind::State { block: b, index },
                    lower: f64::NEG_INFINITY,
                    upper: f64::INFINITY,
                });
            }
            let colscale: Vec<f64> = (0..cols.len())
                .map(|c| 10f64.powf(2.0 * rng.next()) * (1.0 + c as f64 * 0.1))
                .collect();
            let j = DMatrix::from_fn(m, cols.len(), |_, c| rng.next() * colscale[c]);
            lin.r.extend((0..m).map(|_| rng.next()));
            lin.blocks.push((cols, j));
        }
        (params, lin)
    }

    pub(super) fn rel_err(a: &[f64], b: &[f64]) -> f64 {
        let scale = b
            .iter()
            .map(|v| v * v)
            .sum::<f64>()
            .sqrt()
            .max(f64::MIN_POSITIVE);
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).powi(2))
            .sum::<f64>()
            .sqrt()
            / scale
    }

    pub(super) fn marquardt_scale(diag: &[f64]) -> Vec<f64> {
        let dmax = diag.iter().copied().fold(0.0, f64::max);
        diag.iter().map(|v| v.max(1e-14 * dmax)).collect()
    }

    /// The exact minimiser of `½dᵀ(H + λD)d + gᵀd` with component `fixed.0` held at `fixed.1`
    /// (the solution of the bounded QP whose only active bound is that one).
    pub(super) fn dense_exact(
        h: &DMatrix<f64>,
        g: &[f64],
        lambda: f64,
        scale: &[f64],
        fixed: Option<(usize, f64)>,
    ) -> Vec<f64> {
        let n = g.len();
        let mut m = h.clone();
        for i in 0..n {
            m[(i, i)] += lambda * scale[i];
        }
        let free: Vec<usize> = (0..n).filter(|&i| fixed.is_none_or(|f| f.0 != i)).collect();
        let mf = DMatrix::from_fn(free.len(), free.len(), |x, y| m[(free[x], free[y])]);
        let rhs = DVector::from_fn(free.len(), |x, _| {
            -g[free[x]] - fixed.map_or(0.0, |(k, v)| m[(free[x], k)] * v)
        });
        let sol = mf.cholesky().unwrap().solve(&rhs);
        let mut d = vec![0.0; n];
        for (x, &i) in free.iter().enumerate() {
            d[i] = sol[x];
        }
        if let Some((k, v)) = fixed {
            d[k] = v;
        }
        d
    }

    /// The dense predicted reduction `−(2gᵀd + dᵀHd)`.
    pub(super) fn dense_pred(h: &DMatrix<f64>, g: &[f64], d: &[f64]) -> f64 {
        let dv = DVector::from_column_slice(d);
        -(2.0 * DVector::from_column_slice(g).dot(&dv) + dv.dot(&(h * &dv)))
    }

    /// Compare the member covariances with the dense one over the same index set, entry by entry
    /// relative to `√(C_ii C_jj)`; returns the largest such difference.
    pub(super) fn compare_covariance(a: &Arrowhead, keep: &[usize], h: &DMatrix<f64>) -> f64 {
        let ac = a.covariance(keep);
        let mut index: Vec<usize> = keep.to_vec();
        index.extend(a.own.iter().flatten());
        index.sort_unstable();
        let dense = covariance(h, &index, 2.0);
        let mut worst = 0.0f64;
        for b in 0..a.own.len() {
            let m = ac.member(b, 2.0);
            for (x, &i) in m.index.iter().enumerate() {
                let xi = dense.index.iter().position(|&k| k == i).unwrap();
                for (y, &j) in m.index.iter().enumerate() {
                    let yj = dense.index.iter().position(|&k| k == j).unwrap();
                    let s = (dense.crb[(xi, xi)] * dense.crb[(yj, yj)]).sqrt();
                    worst = worst.max((m.crb[(x, y)] - dense.crb[(xi, yj)]).abs() / s);
                    worst =
                        worst.max((m.scaled[(x, y)] - dense.scaled[(xi, yj)]).abs() / (2.0 * s));
                }
            }
        }
        println!(
            "condition {:.4e} (dense {:.4e}), worst covariance difference {worst:.2e}",
            ac.condition, dense.condition
        );
        assert_eq!(ac.singular, dense.singular);
        let cond_rel = (ac.condition - dense.condition).abs() / dense.condition;
        assert!(
            cond_rel < 1e-6,
            "condition {} vs dense {}",
            ac.condition,
            dense.condition
        );
        // Same weakest direction (up to sign): the largest components name the same parameters.
        assert_eq!(ac.weakest[0].0, dense.weakest[0].0);
        let dot: f64 = ac
            .weakest
            .iter()
            .map(|&(i, v)| v * dense.weakest.iter().find(|w| w.0 == i).unwrap().1)
            .sum();
        assert!(
            dot.abs() > 1.0 - 1e-6,
            "weakest directions differ: |v·w| = {dot}"
        );
        worst
    }
}

#[cfg(test)]
mod tests {
    use super::tests_support::*;
    use super::*;

    #[test]
    fn random_arrowhead_step_and_covariance_match_dense() {
        let (mut params, lin) = random_problem(5, 7, 4, 30);
        let a = Arrowhead::from_parts(&params, &[], &lin).unwrap();
        let (h, g) = a.dense();
        let (h2, g2) = lin.normal_equations(params.len());
        assert!((&h - &h2).abs().max() <= 1e-12 * h2.abs().max());
        assert!(rel_err(&g, &g2) < 1e-14);
        let scale = marquardt_scale(&a.diagonal());
        let p = vec![0.0; params.len()];
        for lambda in [1e-10, 1e-3, 1.0] {
            let d = a.step_with(&params, &[], &p, lambda, &scale).unwrap();
            let e = dense_exact(&h, &g, lambda, &scale, None);
            assert!(
                rel_err(&d, &e) < EXACT_REL,
                "λ = {lambda}: {}",
                rel_err(&d, &e)
            );
            let (pa, pd) = (a.predicted_reduction(&d), dense_pred(&h, &g, &d));
            assert!((pa - pd).abs() < EXACT_REL * pd.abs(), "{pa} vs {pd}");
        }
        // An active bound on a shared term: the step stops on it, the rest re-optimised.
        let lambda = 1e-3;
        let free = dense_exact(&h, &g, lambda, &scale, None);
        let k = 2;
        let edge = 0.5 * free[k];
        if edge > 0.0 {
            params[k].upper = edge;
        } else {
            params[k].lower = edge;
        }
        let d = a.step_with(&params, &[], &p, lambda, &scale).unwrap();
        let e = dense_exact(&h, &g, lambda, &scale, Some((k, edge)));
        assert!(rel_err(&d, &e) < QP_REL, "bounded: {}", rel_err(&d, &e));
        // A state bound breaks the exact elimination: refused.
        let mut bounded_state = params.clone();
        let last = bounded_state.len() - 1;
        bounded_state[last].upper = 1.0;
        assert!(Arrowhead::from_parts(&bounded_state, &[], &lin).is_none());

        // Covariance: all shared terms, and with one left out (as at a bound).
        let all: Vec<usize> = a.shared.clone();
        let worst = compare_covariance(&a, &all, &h);
        assert!(worst < EXACT_REL, "covariance: {worst}");
        let some: Vec<usize> = vec![0, 1, 3, 4];
        let worst = compare_covariance(&a, &some, &h);
        assert!(worst < EXACT_REL, "covariance without term 2: {worst}");
    }
}

#[cfg(test)]
mod singular_tests {
    use super::tests_support::*;
    use super::*;
    use crate::fit::core::uncertainty::covariance;

    /// A state with no influence on the data: singular as in the dense treatment, the same
    /// pseudo-inverse for the rest, and that state named as the weakest direction.
    #[test]
    fn uninfluential_state_is_singular_as_dense() {
        let (params, mut lin) = random_problem(4, 6, 3, 25);
        let dead = lin.blocks[1].0[4 + 2];
        lin.blocks[1].1.column_mut(4 + 2).fill(0.0);
        let a = Arrowhead::from_parts(&params, &[], &lin).unwrap();
        let (h, _) = a.dense();
        let all: Vec<usize> = (0..params.len()).collect();
        let dense = covariance(&h, &all, 1.0);
        let ac = a.covariance(&a.shared);
        assert!(dense.singular && ac.singular);
        assert_eq!(ac.weakest[0].0, dead);
        assert_eq!(dense.weakest[0].0, dead);
        assert!(ac.condition.is_infinite());
        for b in 0..3 {
            let m = ac.member(b, 1.0);
            for (x, &i) in m.index.iter().enumerate() {
                for (y, &j) in m.index.iter().enumerate() {
                    let d = (m.crb[(x, y)] - dense.crb[(i, j)]).abs();
                    let s = (dense.crb[(i, i)] * dense.crb[(j, j)])
                        .sqrt()
                        .max(f64::MIN_POSITIVE);
                    assert!(d <= EXACT_REL * s || d == 0.0, "({i}, {j}): {d:e}");
                }
            }
        }
    }
}

#[cfg(test)]
mod group_tests {
    use super::tests_support::*;
    use super::*;
    use crate::fit::build::{ProblemSpec, Stage};
    use crate::fit::config::{FitConfig, TermKey};
    use crate::fit::core::solver::qp_step;
    use crate::input::load_shot;
    use crate::physics::FlightContext;
    use crate::simulate::synth::{load_spec, resolve_facility, simulate_shot};
    use crate::simulate::write::write_shot;
    use std::collections::BTreeSet;
    use std::path::PathBuf;

    /// A three-shot group of the bundled capsule campaign (C-01, C-05, C-09), laid out at a start
    /// 3 % off the true terms and at the true initial states.
    fn group_problem() -> (FitProblem, Vec<f64>) {
        let g = group_setup();
        (g.problem, g.p0)
    }

    struct GroupSetup {
        problem: FitProblem,
        p0: Vec<f64>,
        shots: Vec<crate::input::Shot>,
        ctxs: Vec<FlightContext>,
        config: FitConfig,
    }

    fn group_setup() -> GroupSetup {
        let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
        let dir = tempfile::tempdir().unwrap();
        let mut shots = vec![];
        let mut states = vec![];
        for k in [1, 5, 9] {
            let spec =
                load_spec(&root.join(format!("ranges/campaign/specs/C-{k:02}.toml"))).unwrap();
            let facility = resolve_facility(&spec).unwrap();
            let syn = simulate_shot(&spec, &facility).unwrap();
            let written = write_shot(&syn, &spec, &facility, dir.path()).unwrap();
            shots.push(load_shot(&written.shot).unwrap());
            let i = &spec.initial;
            states.push([
                i.x_m,
                i.y_m,
                i.z_m,
                i.vx_m_s,
                i.vy_m_s,
                i.vz_m_s,
                i.roll_deg.to_radians(),
                i.pitch_deg.to_radians(),
                i.yaw_deg.to_radians(),
                i.p_rad_s,
                i.q_rad_s,
                i.r_rad_s,
            ]);
        }
        let config = FitConfig::load(&root.join("ranges/campaign/fit.toml")).unwrap();
        let ctxs: Vec<FlightContext> = shots.iter().map(|s| s.flight_context()).collect();
        // The campaign's true terms (ranges/campaign/specs/C-01.toml), 3 % off.
        let truth = |k: &TermKey| -> f64 {
            let v = match k.key().as_str() {
                "CA.a0" => 1.55,
                "CA.a2" => -1.2,
                "CA.m1" => -0.10,
                "CN.a1" => 0.25,
                "Cm.a1" => -0.12,
                "Cm.a3" => 0.05,
                "Cmqs.a0" => 0.15,
                "Cmqs.a2" => -8.0,
                _ => 0.0,
            };
            1.03 * v
        };
        let refs: Vec<_> = shots.iter().collect();
        let rejected = vec![BTreeSet::new(); shots.len()];
        let lay = ProblemSpec {
            shots: &refs,
            ctxs: &ctxs,
            config: &config,
            mach_ref: 2.5,
        }
        .build(&Stage {
            free_terms: &config.free,
            zero_terms: &[],
            aero_start: &truth,
            states: &states,
            rejected: &rejected,
        });
        GroupSetup {
            problem: lay.problem,
            p0: lay.p0,
            shots,
            ctxs,
            config,
        }
    }

    /// Largest relative difference of the numbers of two JSON values (`elapsed_s` left out, values
    /// below `floor` in magnitude compared absolutely); any other difference is a panic.
    fn json_diff(a: &serde_json::Value, b: &serde_json::Value, path: &str, floor: f64) -> f64 {
        use serde_json::Value;
        match (a, b) {
            (Value::Object(x), Value::Object(y)) => {
                assert_eq!(x.len(), y.len(), "{path}: fields differ");
                x.iter()
                    .filter(|(k, _)| k.as_str() != "elapsed_s")
                    .map(|(k, v)| json_diff(v, &y[k], &format!("{path}.{k}"), floor))
                    .fold(0.0, f64::max)
            }
            (Value::Array(x), Value::Array(y)) => {
                assert_eq!(x.len(), y.len(), "{path}: lengths differ");
                x.iter()
                    .zip(y)
                    .enumerate()
                    .map(|(i, (v, w))| json_diff(v, w, &format!("{path}[{i}]"), floor))
                    .fold(0.0, f64::max)
            }
            (Value::Number(x), Value::Number(y)) => {
                let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
                // Correlations lie in [−1, 1]: compared absolutely (a correlation of 1e-3 has no
                // more relative digits than the covariance it comes from has absolute ones).
                let floor = if path.contains(".correlation") {
                    1.0
                } else {
                    floor
                };
                (x - y).abs() / x.abs().max(y.abs()).max(floor)
            }
            _ => {
                assert_eq!(a, b, "{path}");
                0.0
            }
        }
    }

    /// The group's member results from the Schur covariance equal those from the dense
    /// information matrix (the assembly before the Schur path) at the same solution.
    #[test]
    fn group_members_from_schur_equal_dense_assembly() {
        use crate::fit::assess::{assemble_member, FitLog, Member, Solution, Solved};
        use crate::fit::core::solver::{solve, SolveOptions};
        use crate::fit::result::StartInfo;
        let g = group_setup();
        let run = solve(
            &g.problem,
            g.p0.clone(),
            &SolveOptions::new(30, g.config.settings.chi2_tolerance),
        );
        let schur = Solved::new(&g.problem, &run.p).unwrap();
        let dense = Solved::new_dense(&g.problem, &run.p).unwrap();
        let start = StartInfo {
            method: "test".into(),
            candidates: vec![],
            winner: 0,
        };
        let mut log = FitLog::default();
        log.push(&run);
        let solution = Solution {
            problem: &g.problem,
            run: &run,
            log: &log,
            start: &start,
            t0: std::time::Instant::now(),
        };
        let no_rejection = BTreeSet::new();
        let mut worst = 0.0f64;
        for b in 0..g.shots.len() {
            let member = |solved: &Solved| {
                let one = Member {
                    shot: &g.shots[b],
                    ctx: &g.ctxs[b],
                    rejected: &no_rejection,
                    block: b,
                };
                let r = assemble_member(&g.config, &solution, &one, Some(solved));
                serde_json::to_value(&r).unwrap()
            };
            // Below 1e-12 (e.g. a zero spin's rounding) numbers are compared absolutely.
            worst = worst.max(json_diff(&member(&schur), &member(&dense), "", 1e-12));
        }
        println!("member results, Schur vs dense assembly: worst relative difference {worst:.1e}");
        assert!(worst < EXACT_REL, "{worst}");
        for k in [3, 8] {
            let (a, b) = (schur.leading(k, 1.3), dense.leading(k, 1.3));
            let d = (&a.crb - &b.crb).abs().max() / b.crb.abs().max();
            assert!(d < EXACT_REL, "leading {k}: {d}");
        }
    }

    #[test]
    fn group_problem_step_and_covariance_match_dense() {
        let (mut problem, p) = group_problem();
        problem.jacobian_tolerance = None;
        let lin = problem.linearise(&p).unwrap();
        let a = Arrowhead::new(&problem, &lin).expect("a group problem is an arrowhead");
        assert_eq!(a.own.len(), 3);
        let (h, g) = lin.normal_equations(problem.n_params());
        let scale = marquardt_scale(&a.diagonal());
        let dense_ne = NormalEquations::Dense {
            h: h.clone(),
            g: g.clone(),
        };
        // Bounds inactive (the campaign config has none): exact.
        for lambda in [1e-10, 1e-3, 1e2] {
            let d = a.step(&problem, &p, lambda, &scale).unwrap();
            let e = dense_exact(&h, &g, lambda, &scale, None);
            let q = qp_step(&problem, &p, &dense_ne, lambda, &scale).unwrap();
            println!(
                "λ = {lambda:e}: |Schur − exact| {:.1e}, |dense QP − exact| {:.1e}",
                rel_err(&d, &e),
                rel_err(&q, &e)
            );
            assert!(
                rel_err(&d, &e) < EXACT_REL,
                "λ = {lambda}: {}",
                rel_err(&d, &e)
            );
            let (pa, pd) = (a.predicted_reduction(&d), dense_pred(&h, &g, &d));
            assert!((pa - pd).abs() < EXACT_REL * pd.abs(), "{pa} vs {pd}");
        }
        // One shared term's bound cuts the step in half: active.
        let lambda = 1e-3;
        let free = dense_exact(&h, &g, lambda, &scale, None);
        let k = (0..a.shared.len())
            .max_by(|&x, &y| (free[x] / p[x]).abs().total_cmp(&(free[y] / p[y]).abs()))
            .unwrap();
        let edge = p[k] + 0.5 * free[k];
        if free[k] > 0.0 {
            problem.params[k].upper = edge;
        } else {
            problem.params[k].lower = edge;
        }
        let d = a.step(&problem, &p, lambda, &scale).unwrap();
        let e = dense_exact(&h, &g, lambda, &scale, Some((k, edge - p[k])));
        let q = qp_step(&problem, &p, &dense_ne, lambda, &scale).unwrap();
        println!(
            "bound on {} active: |Schur − exact| {:.1e}, |dense QP − exact| {:.1e}, |Schur − dense QP| {:.1e}",
            problem.params[k].name,
            rel_err(&d, &e),
            rel_err(&q, &e),
            rel_err(&d, &q)
        );
        assert!(rel_err(&d, &e) < QP_REL, "{}", rel_err(&d, &e));

        // Covariance: all shared terms, and with the bounded one left out.
        let all = a.shared.clone();
        let worst = compare_covariance(&a, &all, &h);
        println!("covariance, all terms: worst relative difference {worst:.1e}");
        assert!(worst < EXACT_REL, "covariance: {worst}");
        let some: Vec<usize> = all.iter().copied().filter(|&i| i != k).collect();
        let worst = compare_covariance(&a, &some, &h);
        println!(
            "covariance, {} held: worst relative difference {worst:.1e}",
            problem.params[k].name
        );
        assert!(worst < EXACT_REL, "covariance: {worst}");
    }
}
