//! Shot-to-shot scatter of a group's shared terms as a variance component.
//!
//! A single fit's σ is its statistical error at the measurement noise. Two models of one drawing
//! still differ (CG, mass, surface, launch), so the members of a group scatter more than their σ's
//! say, and the joint fit's σ of a shared term, shrinking as 1/√n however much they disagree,
//! describes the members' mean, not the vehicle's.
//!
//! ## Model
//!
//! Member i's single fit gives the shared terms y_i with covariance C_i (its reported, χ²_ν-scaled
//! covariance). The random-effects model (multivariate meta-analysis: Jackson, Riley & White,
//! "Multivariate meta-analysis: potential and promise", *Stat. Med.* 30, 2011, §2) is
//!
//! y_i = θ + η_i + ε_i,  η_i ~ N(0, T),  ε_i ~ N(0, C_i),  T = diag(τ_1², …, τ_k²),
//!
//! so y_i ~ N(θ, V_i), V_i = C_i + T. For given T the estimate of θ is the generalised
//! least-squares mean θ̂ = S⁻¹ Σ W_i y_i, W_i = V_i⁻¹, S = Σ W_i, of covariance S⁻¹.
//!
//! ## T by restricted maximum likelihood
//!
//! T maximises the restricted (REML) log-likelihood (Patterson & Thompson, *Biometrika* 58, 1971;
//! Harville, *JASA* 72, 1977, eq. 2.6)
//!
//! ℓ_R(T) = −½ [Σ log|V_i| + log|S| + Σ r_iᵀ W_i r_i],  r_i = y_i − θ̂,
//!
//! which, unlike the plain likelihood, allows for θ being estimated (it is unbiased for one term
//! with equal σ's: τ̂² = s² − σ²). It is found by Fisher scoring on τ² ≥ 0 (Harville 1977, §6), with
//! score and expected information
//!
//! ∂ℓ_R/∂τ_j² = −½ tr(P D_j) + ½ yᵀ P D_j P y,  F_jl = ½ tr(P D_j P D_l),
//!
//! P = W − W X S⁻¹ Xᵀ W on the stacked members (X stacks identities, D_j is the indicator of term
//! j in every member's block), so that P y has blocks W_i r_i and P's blocks are
//! P_im = δ_im W_i − W_i S⁻¹ W_m. A component at 0 with a negative score stays there (the
//! boundary); a step that lowers ℓ_R is halved.
//!
//! ## What is reported
//!
//! - `tau` = τ̂_j and its 95 % interval from the profile restricted likelihood,
//!   {τ_j : 2 (ℓ_R(T̂) − max_{T: τ_j fixed} ℓ_R) ≤ χ²₁(0.95)} (Hardy & Thompson, "A likelihood
//!   approach to meta-analysis with random effects", *Stat. Med.* 15, 1996): asymmetric, with a
//!   lower end at 0 when the members are consistent with no scatter.
//! - `i2` = τ²/(τ² + s̃²), s̃² = (n − 1) Σw_i / ((Σw_i)² − Σw_i²), w_i = 1/C_i,jj, the typical
//!   single-fit variance (Higgins & Thompson, "Quantifying heterogeneity in a meta-analysis",
//!   *Stat. Med.* 21, 2002, §3).
//! - `value` = θ̂(T̂), the random-effects (two-stage) estimate, of covariance S⁻¹(T̂): the total
//!   covariance. Not the joint fit's value: when the shots differ, the joint fit of one set of terms
//!   to all their stations is biased, not only over-confident — the terms it can bend absorb the
//!   members' differences (an α_t² drag term takes up the shot-to-shot scatter of C_A0, and C_mqs
//!   follows through each shot's α_t history), and in twin campaigns with 10 % scatter in C_mqs its
//!   value lies 10–100 of its σ's from the population mean while the single fits, each right
//!   within its σ, combine to the mean (docs/calibration.md). The price: a term the single fits pin
//!   poorly and far from linearly (an α_t² damping term from one small-amplitude shot) is combined
//!   from their estimates, not fitted to all the stations at once, and can lie a σ or so from the
//!   joint fit's even when the members agree.
//! - `sigma_statistical`, the fixed-effect σ: the joint fit's σ when there is one, else S⁻¹(0).
//! - `sigma_prediction` = √(σ_total² + τ²), the σ of a new shot's value, and its 95 % interval
//!   `prediction_ci95` = value ± t_{n−2} σ_prediction (Higgins, Thompson & Spiegelhalter, "A
//!   re-evaluation of random-effects meta-analysis", *JRSS A* 172, 2009, §3.2, eq. 12: the t
//!   quantile allows for τ̂ from few members; ±2σ_prediction covers a new shot about 91 % of the time
//!   with 8–12 members, the t interval about 95 %).
//!
//! A member whose single fit has another reference Mach (each shot its own, when the configuration
//! sets none) is re-expressed at the group's first ([`reference_shift`]), so that with terms in M
//! (a Mach-trend group) τ of an intercept is the members' scatter about the trend at the group's
//! M_ref.
//!
//! The terms are standardised before the iteration (each by the median of its members' σ's), so
//! that the Fisher matrix is of order one whatever the terms' units.

use crate::fit::config::TermKey;
use crate::fit::core::uncertainty::t_quantile_975;
use crate::fit::result::group::{LeftOut, Repeatability, RepeatabilityTerm};
use crate::fit::result::{CoefficientEstimate, Correlation, FitResult};
use nalgebra::{DMatrix, DVector};

/// Largest |M_ref − M_ref,group| at which two reference Mach numbers count as the same (they are
/// written rounded to 0.01).
const MACH_REF_SAME: f64 = 1e-9;
/// χ²₁ upper 5 % point: the profile-likelihood drop that bounds the 95 % interval of τ.
pub const CHI2_1_95: f64 = 3.841_458_820_694_124;
/// Fisher-scoring iterations at most (the iteration converges in a handful; a flat likelihood
/// along a component whose members carry no information on it may take a few tens).
const MAX_SCORING_ITERATIONS: usize = 200;
/// Smallest rise of ℓ_R a scoring step must promise (sᵀF⁻¹s) to be taken: 1e-9 is far below
/// any difference of the likelihood that matters (the interval is a drop of 3.84) and above its
/// rounding (~1e-13 |ℓ_R|).
const LOGLIK_RISE_MIN: f64 = 1e-9;
/// Step halvings at most per iteration.
const MAX_HALVINGS: usize = 40;
/// Convergence: the largest change of a standardised τ² (unit: the typical single-fit variance)
/// below this. 1e-8 (τ = 1e-4 of a single fit's σ) is far below any τ that could be told from
/// zero with tens of members.
const TAU2_TOLERANCE: f64 = 1e-8;
/// Relative width of the bracket at which an end of the τ interval is taken (printed with 3–4
/// digits).
const CI_RELATIVE_TOLERANCE: f64 = 1e-5;
/// |2 Δℓ − χ²| below which a point is the end of the τ interval: 1e-6 in the χ² units of the drop,
/// far below what moves a printed digit of τ.
const DROP_TOLERANCE: f64 = 1e-6;
/// Regula-falsi steps at most per end (it takes a handful; bisection from 2⁶⁰ would take 60).
const MAX_END_ITERATIONS: usize = 100;
/// Doublings at most while bracketing the upper end of the τ interval (2⁶⁰ × the typical
/// variance: any finite data set has dropped 3.84 in ℓ_R long before).
const MAX_BRACKET_DOUBLINGS: usize = 60;

/// The members' estimates in standardised units.
#[derive(Debug, Clone)]
pub struct Members {
    /// y_i, one per member.
    pub y: Vec<DVector<f64>>,
    /// C_i, one per member.
    pub c: Vec<DMatrix<f64>>,
}

/// ℓ_R and what Fisher scoring needs at one T.
#[derive(Debug, Clone)]
struct Eval {
    loglik: f64,
    score: DVector<f64>,
    fisher: DMatrix<f64>,
    theta: DVector<f64>,
    s_inv: DMatrix<f64>,
}

/// F_jl = ½ Σ_{i,m} (P_im)_jl² with P_im = δ_im W_i − B_i W_m, B_i = W_i S⁻¹ (module page), in
/// O(n k³ + k⁴) rather than the O(n² k³) of forming every block: expanding the square,
///
/// Σ_{i,m} (P_im)_jl² = Σ_i (W_i)_jl² − 2 Σ_i (W_i)_jl (B_i W_i)_jl + Σ_{p,q} G_j[p,q] H_l[p,q],
///
/// G_j = Σ_i b_ij b_ijᵀ (b_ij the j-th row of B_i), H_l = Σ_m w_ml w_mlᵀ (w_ml the l-th column of
/// W_m), since Σ_{i,m} (Σ_p B_i[j,p] W_m[p,l])² factors into the two sums.
fn fisher_information(w: &[DMatrix<f64>], b: &[DMatrix<f64>]) -> DMatrix<f64> {
    let k = w.first().map_or(0, |wi| wi.nrows());
    let mut diagonal = DMatrix::<f64>::zeros(k, k);
    // Row j of `g` is G_j laid out by (p, q); row l of `h` is H_l, so that Σ_{p,q} G_j H_l is
    // (g hᵀ)_jl, one matrix product.
    let mut g = DMatrix::<f64>::zeros(k, k * k);
    let mut h = DMatrix::<f64>::zeros(k, k * k);
    for (wi, bi) in w.iter().zip(b) {
        let bw = bi * wi;
        for l in 0..k {
            for j in 0..k {
                diagonal[(j, l)] += wi[(j, l)] * (wi[(j, l)] - 2.0 * bw[(j, l)]);
            }
        }
        for j in 0..k {
            for q in 0..k {
                let (bjq, wqj) = (bi[(j, q)], wi[(q, j)]);
                for p in 0..k {
                    g[(j, p * k + q)] += bi[(j, p)] * bjq;
                    h[(j, p * k + q)] += wi[(p, j)] * wqj;
                }
            }
        }
    }
    (diagonal + g * h.transpose()) * 0.5
}

impl Members {
    fn k(&self) -> usize {
        self.y.first().map_or(0, |y| y.len())
    }

    /// ℓ_R, its score and expected information at `tau2` (module page), or `None` when a V_i or
    /// S is not positive definite.
    fn eval(&self, tau2: &[f64]) -> Option<Eval> {
        let k = self.k();
        let t = DMatrix::from_diagonal(&DVector::from_column_slice(tau2));
        let mut w = Vec::with_capacity(self.y.len());
        let mut s = DMatrix::zeros(k, k);
        let mut sy = DVector::zeros(k);
        let mut logdet_v = 0.0;
        for (y, c) in self.y.iter().zip(&self.c) {
            let chol = (c + &t).cholesky()?;
            logdet_v += 2.0 * chol.l().diagonal().iter().map(|d| d.ln()).sum::<f64>();
            let wi = chol.inverse();
            s += &wi;
            sy += &wi * y;
            w.push(wi);
        }
        let chol_s = s.clone().cholesky()?;
        let logdet_s = 2.0 * chol_s.l().diagonal().iter().map(|d| d.ln()).sum::<f64>();
        let s_inv = chol_s.inverse();
        let theta = &s_inv * sy;
        let u: Vec<DVector<f64>> = w
            .iter()
            .zip(&self.y)
            .map(|(wi, y)| wi * (y - &theta))
            .collect();
        let quad: f64 = u
            .iter()
            .zip(&self.y)
            .map(|(ui, y)| ui.dot(&(y - &theta)))
            .sum();
        let b: Vec<DMatrix<f64>> = w.iter().map(|wi| wi * &s_inv).collect();
        let mut score = DVector::zeros(k);
        for ((wi, bi), ui) in w.iter().zip(&b).zip(&u) {
            let p_ii = wi - bi * wi;
            for j in 0..k {
                score[j] += -0.5 * p_ii[(j, j)] + 0.5 * ui[j] * ui[j];
            }
        }
        let fisher = fisher_information(&w, &b);
        Some(Eval {
            loglik: -0.5 * (logdet_v + logdet_s + quad),
            score,
            fisher,
            theta,
            s_inv,
        })
    }

    /// The REML T from `start`, with the components where `free` is false held at their start.
    /// Returns T̂ and the evaluation there.
    fn maximize(&self, start: &[f64], free: &[bool]) -> Option<(Vec<f64>, Eval)> {
        let mut tau2 = start.to_vec();
        let mut e = self.eval(&tau2)?;
        for _ in 0..MAX_SCORING_ITERATIONS {
            // The active components: free, and inside or pushed inward.
            let active: Vec<usize> = (0..tau2.len())
                .filter(|&j| free[j] && (tau2[j] > 0.0 || e.score[j] > 0.0))
                .collect();
            if active.is_empty() {
                break;
            }
            let fa = DMatrix::from_fn(active.len(), active.len(), |a, b| {
                e.fisher[(active[a], active[b])]
            });
            let sa = DVector::from_fn(active.len(), |a, _| e.score[active[a]]);
            let delta = match fa.clone().cholesky() {
                Some(ch) => ch.solve(&sa),
                // A singular information (a component no member informs): steepest ascent.
                None => sa.clone(),
            };
            // Converged when the step promises no rise of ℓ_R (the Newton decrement; a line search
            // there only halves into rounding noise).
            if sa.dot(&delta) < LOGLIK_RISE_MIN {
                break;
            }
            let mut step = 1.0;
            let mut next = None;
            for _ in 0..MAX_HALVINGS {
                let mut cand = tau2.clone();
                for (a, &j) in active.iter().enumerate() {
                    cand[j] = (tau2[j] + step * delta[a]).max(0.0);
                }
                if let Some(ec) = self.eval(&cand) {
                    if ec.loglik >= e.loglik {
                        next = Some((cand, ec));
                        break;
                    }
                }
                step *= 0.5;
            }
            let Some((cand, ec)) = next else { break };
            let change = cand
                .iter()
                .zip(&tau2)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            tau2 = cand;
            e = ec;
            if change < TAU2_TOLERANCE {
                break;
            }
        }
        Some((tau2, e))
    }

    /// A start of the iteration: per component the moment estimate of τ² from the members'
    /// marginal values (DerSimonian & Laird, *Controlled Clinical Trials* 7, 1986), clamped at 0.
    fn moment_start(&self) -> Vec<f64> {
        let n = self.y.len() as f64;
        (0..self.k())
            .map(|j| {
                let w: Vec<f64> = self.c.iter().map(|c| 1.0 / c[(j, j)]).collect();
                let sw: f64 = w.iter().sum();
                let sw2: f64 = w.iter().map(|v| v * v).sum();
                let mean = w.iter().zip(&self.y).map(|(wi, y)| wi * y[j]).sum::<f64>() / sw;
                let q: f64 = w
                    .iter()
                    .zip(&self.y)
                    .map(|(wi, y)| wi * (y[j] - mean).powi(2))
                    .sum();
                ((q - (n - 1.0)) / (sw - sw2 / sw)).max(0.0)
            })
            .collect()
    }

    /// The REML fit from the moment start.
    pub fn reml(&self) -> Option<Reml> {
        let free = vec![true; self.k()];
        let (tau2, e) = self.maximize(&self.moment_start(), &free)?;
        let fixed_effect = self.eval(&vec![0.0; self.k()])?;
        Some(Reml {
            tau2,
            loglik: e.loglik,
            theta: e.theta,
            s_inv: e.s_inv,
            s_inv_fixed: fixed_effect.s_inv,
        })
    }

    /// The profile restricted log-likelihood of component `j` at τ_j² = `t`.
    fn profile(&self, best: &Reml, j: usize, t: f64) -> Option<f64> {
        let mut start = best.tau2.clone();
        start[j] = t;
        let mut free = vec![true; self.k()];
        free[j] = false;
        self.maximize(&start, &free).map(|(_, e)| e.loglik)
    }

    /// The drop of the profile at τ_j² = `t` less the χ² point, 2 (ℓ_R(T̂) − ℓ_p(t)) − χ²₁(0.95):
    /// negative inside the interval, positive outside (+∞ where ℓ_p cannot be evaluated).
    fn excess_drop(&self, best: &Reml, j: usize, t: f64) -> f64 {
        self.profile(best, j, t)
            .map_or(f64::INFINITY, |l| 2.0 * (best.loglik - l) - CHI2_1_95)
    }

    /// The end of the interval between `inside` (excess drop `g_in` < 0) and `out` (`g_out` > 0):
    /// the Illinois variant of regula falsi (Dowell & Jarratt, *BIT* 11, 1971), which keeps the
    /// bracket and converges superlinearly on the smooth profile; a bisection step where the
    /// profile could not be evaluated.
    fn interval_end(&self, best: &Reml, j: usize, ends: [(f64, f64); 2]) -> f64 {
        let [(mut a, mut ga), (mut b, mut gb)] = ends;
        let mut last = 0;
        for _ in 0..MAX_END_ITERATIONS {
            if (b - a).abs() <= CI_RELATIVE_TOLERANCE * a.abs().max(b.abs()) {
                break;
            }
            let secant = b - gb * (b - a) / (gb - ga);
            let (lo, hi) = (a.min(b), a.max(b));
            let x = if gb.is_finite() && secant > lo && secant < hi {
                secant
            } else {
                0.5 * (a + b)
            };
            let gx = self.excess_drop(best, j, x);
            if gx.abs() < DROP_TOLERANCE {
                return x;
            }
            if gx > 0.0 {
                (b, gb) = (x, gx);
                if last == 1 {
                    ga *= 0.5;
                }
                last = 1;
            } else {
                (a, ga) = (x, gx);
                if last == -1 {
                    gb *= 0.5;
                }
                last = -1;
            }
        }
        0.5 * (a + b)
    }

    /// The profile-likelihood 95 % interval of τ_j² (module page).
    pub fn tau2_interval(&self, best: &Reml, j: usize) -> [f64; 2] {
        let hat = best.tau2[j];
        // At τ̂² the profile is ℓ_R(T̂): the excess drop is −χ².
        let at_hat = (hat, -CHI2_1_95);
        let lo = match self.excess_drop(best, j, 0.0) {
            g0 if hat > 0.0 && g0 > 0.0 => self.interval_end(best, j, [at_hat, (0.0, g0)]),
            _ => 0.0,
        };
        // Bracket the upper end from the larger of τ̂² and the typical variance (1 standardised).
        let mut inside = at_hat;
        let mut out = 2.0 * hat.max(1.0);
        let mut g_out = self.excess_drop(best, j, out);
        let mut doublings = 0;
        while g_out <= 0.0 {
            inside = (out, g_out);
            out *= 2.0;
            g_out = self.excess_drop(best, j, out);
            doublings += 1;
            if doublings > MAX_BRACKET_DOUBLINGS {
                return [lo, f64::INFINITY];
            }
        }
        [lo, self.interval_end(best, j, [inside, (out, g_out)])]
    }
}

/// The REML estimate, standardised units.
#[derive(Debug, Clone)]
pub struct Reml {
    /// T̂'s diagonal.
    pub tau2: Vec<f64>,
    /// ℓ_R at T̂.
    pub loglik: f64,
    /// θ̂ at T̂.
    pub theta: DVector<f64>,
    /// S⁻¹ at T̂: the covariance of θ̂ under the random-effects model.
    pub s_inv: DMatrix<f64>,
    /// S⁻¹ at T = 0: the fixed-effect covariance of the members' combination.
    pub s_inv_fixed: DMatrix<f64>,
}

/// One member's estimate of the shared terms (file units), or why it cannot take part.
fn member_estimate(
    fit: &FitResult,
    free: &[TermKey],
    mach_ref: f64,
) -> Result<(DVector<f64>, DMatrix<f64>), String> {
    if !fit.status.is_success() {
        return Err(format!(
            "its single fit did not converge ({})",
            fit.status.as_str()
        ));
    }
    let k = free.len();
    let names = &fit.correlation.names;
    let mut y = DVector::zeros(k);
    let mut sigma = Vec::with_capacity(k);
    let mut pos = Vec::with_capacity(k);
    for (a, term) in free.iter().enumerate() {
        let key = term.key();
        let est = fit
            .term(&key)
            .ok_or_else(|| format!("its single fit has no term {key}"))?;
        let s = est
            .sigma
            .filter(|s| s.is_finite() && *s > 0.0)
            .ok_or_else(|| format!("its single fit gives {key} no σ (held or at a bound)"))?;
        pos.push(
            names
                .iter()
                .position(|n| *n == key)
                .ok_or_else(|| format!("its single fit has no correlation of {key}"))?,
        );
        y[a] = est.value;
        sigma.push(s);
    }
    let mut c = DMatrix::zeros(k, k);
    for a in 0..k {
        for b in 0..k {
            let r = if a == b {
                1.0
            } else {
                fit.correlation
                    .matrix
                    .get(pos[a])
                    .and_then(|row| row.get(pos[b]))
                    .copied()
                    .filter(|r| r.is_finite())
                    .ok_or_else(|| {
                        "its single fit's correlation matrix is incomplete".to_string()
                    })?
            };
            c[(a, b)] = r * sigma[a] * sigma[b];
        }
    }
    if c.clone().cholesky().is_none() {
        return Err(
            "its single fit's covariance of the shared terms is not positive definite".into(),
        );
    }
    let delta = mach_ref - fit.mach_ref;
    if free.iter().any(|k| k.mach_power > 0) && delta.abs() > MACH_REF_SAME {
        let held: Vec<(TermKey, f64)> = fit
            .coefficients
            .iter()
            .filter(|e| e.fixed)
            .map(|e| (e.term_key(), e.value))
            .collect();
        let (a, offset) = reference_shift(free, &held, delta).map_err(|key| {
            format!(
                "its single fit at M_ref = {} re-expressed at the group's {mach_ref} needs {key}, which the group does not fit",
                fit.mach_ref
            )
        })?;
        return Ok((&a * y + offset, &a * c * a.transpose()));
    }
    Ok((y, c))
}

/// The terms of a model in (M − M_i) re-expressed in (M − M_g), `delta` = M_g − M_i: by the
/// binomial theorem on M − M_i = (M − M_g) + delta,
/// `Σ_b c_b (M − M_i)^b = Σ_j c'_j (M − M_g)^j` with `c'_j = Σ_{b≥j} C(b, j) delta^(b−j) c_b`, for
/// each coefficient and α_t power. Returns the matrix on the `free` terms (`c' = A c + offset`) and
/// the offset from the `held` ones, or the key of a term the re-expression needs outside `free`
/// (a held or absent lower-order term that the shift would make non-zero).
pub fn reference_shift(
    free: &[TermKey],
    held: &[(TermKey, f64)],
    delta: f64,
) -> Result<(DMatrix<f64>, DVector<f64>), String> {
    let k = free.len();
    let mut a = DMatrix::zeros(k, k);
    let mut offset = DVector::zeros(k);
    let binomial =
        |b: u32, j: u32| (0..j).fold(1.0, |acc, i| acc * f64::from(b - i) / f64::from(i + 1));
    let weight = |b: u32, j: u32| binomial(b, j) * delta.powi((b - j) as i32);
    for (col, t) in free.iter().enumerate() {
        // A free c_b feeds every lower c'_j of its coefficient and α power.
        for j in 0..=t.mach_power {
            let target = TermKey {
                mach_power: j,
                ..*t
            };
            let row = free
                .iter()
                .position(|f| *f == target)
                .ok_or_else(|| target.key())?;
            a[(row, col)] += weight(t.mach_power, j);
        }
    }
    for (h, v) in held {
        for j in 0..h.mach_power {
            let target = TermKey {
                mach_power: j,
                ..*h
            };
            match free.iter().position(|f| *f == target) {
                Some(row) => offset[row] += weight(h.mach_power, j) * v,
                None if *v != 0.0 => return Err(target.key()),
                None => {}
            }
        }
    }
    Ok((a, offset))
}

/// The statistical covariance of the free terms from a joint fit (`None` rows for terms it gives
/// no σ).
fn joint_covariance(
    free: &[TermKey],
    joint: (&[CoefficientEstimate], &Correlation),
) -> (DMatrix<f64>, Vec<bool>) {
    let (coefficients, correlation) = joint;
    let k = free.len();
    let keys: Vec<String> = free.iter().map(|t| t.key()).collect();
    let sigma: Vec<Option<f64>> = keys
        .iter()
        .map(|key| {
            coefficients
                .iter()
                .find(|c| c.key == *key)
                .and_then(|c| c.sigma)
                .filter(|s| s.is_finite() && *s > 0.0)
        })
        .collect();
    let pos: Vec<Option<usize>> = keys
        .iter()
        .map(|key| correlation.names.iter().position(|n| n == key))
        .collect();
    let mut has = vec![false; k];
    let mut c = DMatrix::zeros(k, k);
    for a in 0..k {
        has[a] = sigma[a].is_some() && pos[a].is_some();
        for b in 0..k {
            if let (Some(sa), Some(sb), Some(pa), Some(pb)) = (sigma[a], sigma[b], pos[a], pos[b]) {
                let r = if a == b {
                    1.0
                } else {
                    correlation
                        .matrix
                        .get(pa)
                        .and_then(|row| row.get(pb))
                        .copied()
                        .filter(|r| r.is_finite())
                        .unwrap_or(0.0)
                };
                c[(a, b)] = r * sa * sb;
            }
        }
    }
    (c, has)
}

/// The variance components of a group's free shared terms from its members' single fits
/// (`singles`, in group order; module page), the joint fit's statistical covariance given by
/// `joint` (its terms and correlation). `None` when fewer than two members can take part or the
/// estimate fails.
pub fn estimate(
    singles: &[FitResult],
    free: &[TermKey],
    mach_ref: f64,
    joint: Option<(&[CoefficientEstimate], &Correlation)>,
) -> Option<Repeatability> {
    let k = free.len();
    if k == 0 {
        return None;
    }
    let mut used = vec![];
    let mut left_out = vec![];
    let (mut ys, mut cs) = (vec![], vec![]);
    for fit in singles {
        match member_estimate(fit, free, mach_ref) {
            Ok((y, c)) => {
                used.push(fit.shot.clone());
                ys.push(y);
                cs.push(c);
            }
            Err(reason) => left_out.push(LeftOut {
                shot: fit.shot.clone(),
                reason,
            }),
        }
    }
    if ys.len() < 2 {
        return None;
    }
    // Standardise each term by the median of its members' σ's (module page).
    let scale: Vec<f64> = (0..k)
        .map(|j| {
            let mut s: Vec<f64> = cs.iter().map(|c| c[(j, j)].sqrt()).collect();
            s.sort_by(f64::total_cmp);
            s[s.len() / 2]
        })
        .collect();
    let d = DMatrix::from_diagonal(&DVector::from_iterator(k, scale.iter().map(|s| 1.0 / s)));
    let members = Members {
        y: ys.iter().map(|y| &d * y).collect(),
        c: cs.iter().map(|c| &d * c * &d).collect(),
    };
    let reml = members.reml()?;
    let unscale = |m: &DMatrix<f64>| DMatrix::from_fn(k, k, |a, b| m[(a, b)] * scale[a] * scale[b]);
    let (stat, has) = match joint {
        Some(j) => joint_covariance(free, j),
        None => (unscale(&reml.s_inv_fixed), vec![true; k]),
    };
    let total = unscale(&reml.s_inv);
    let t975 = t_quantile_975(used.len().saturating_sub(2).max(1));
    let terms = (0..k)
        .map(|j| {
            let tau2 = reml.tau2[j] * scale[j] * scale[j];
            let [lo, hi] = members.tau2_interval(&reml, j);
            let sigma_total = total[(j, j)].max(0.0).sqrt();
            let value = reml.theta[j] * scale[j];
            let sigma_prediction = (sigma_total * sigma_total + tau2).sqrt();
            RepeatabilityTerm {
                key: free[j].key(),
                value,
                tau: tau2.sqrt(),
                tau_ci95: [lo.sqrt() * scale[j], hi.sqrt() * scale[j]],
                i2: i_squared(&cs, j, tau2),
                sigma_statistical: has[j].then(|| stat[(j, j)].sqrt()),
                sigma_total,
                sigma_prediction,
                prediction_ci95: [
                    value - t975 * sigma_prediction,
                    value + t975 * sigma_prediction,
                ],
            }
        })
        .collect();
    let correlation_total = Correlation {
        names: free.iter().map(|t| t.key()).collect(),
        matrix: (0..k)
            .map(|a| {
                (0..k)
                    .map(|b| {
                        let r = total[(a, b)] / (total[(a, a)] * total[(b, b)]).sqrt();
                        if r.is_finite() {
                            r
                        } else {
                            0.0
                        }
                    })
                    .collect()
            })
            .collect(),
    };
    Some(Repeatability {
        method: format!(
            "random effects θ_i = θ + η_i, η_i ~ N(0, diag τ²), from {} members' single fits: τ² by REML (Fisher scoring), its 95 % interval by profile likelihood, value and σ_total those of the random-effects mean",
            used.len()
        ),
        members: used,
        left_out,
        terms,
        correlation_total,
    })
}

/// I² of term `j` at between-shot variance `tau2` (Higgins & Thompson 2002; module page).
fn i_squared(cs: &[DMatrix<f64>], j: usize, tau2: f64) -> f64 {
    let n = cs.len() as f64;
    let w: Vec<f64> = cs.iter().map(|c| 1.0 / c[(j, j)]).collect();
    let sw: f64 = w.iter().sum();
    let sw2: f64 = w.iter().map(|v| v * v).sum();
    let typical = (n - 1.0) * sw / (sw * sw - sw2);
    if tau2 > 0.0 {
        tau2 / (tau2 + typical)
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests;
