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

use crate::fit::core::lanczos::largest_eigenpair;
use crate::fit::core::problem::{Constraints, FitProblem, Linearisation, Param, ParamKind};
use crate::fit::core::qp::bounded_step;
use crate::fit::core::uncertainty::{scaled_inverse, Covariance};
use nalgebra::{DMatrix, DVector};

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
        let prior_block = (lin.n_prior > 0).then(|| lin.blocks.len() - 1);
        for (b, (cols, j)) in lin.blocks.iter().enumerate() {
            let m = j.nrows();
            let rb = DVector::from_column_slice(lin.r.get(row0..row0 + m)?);
            row0 += m;
            let jtj = j.tr_mul(j);
            let jtr = j.tr_mul(&rb);
            if prior_block == Some(b) {
                // The priors' rows bear on the shared terms alone: they add to the shared block.
                for (x, &i) in cols.iter().enumerate() {
                    if apos[i] == NONE {
                        return None;
                    }
                    ga[apos[i]] += jtr[x];
                    for (y, &k) in cols.iter().enumerate() {
                        haa[(apos[i], apos[k])] += jtj[(x, y)];
                    }
                }
                continue;
            }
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

#[cfg(test)]
mod tests;
