//! The spin of a shell whose roll is neither measured nor given, from its yaw motion.
//!
//! Linear theory's tricyclic motion turns its two arms at `φ'_F` and `φ'_S` (per metre of flight)
//! with `φ'_F + φ'_S = P`, `P = I_xx p/(I_yy V)` (Murphy, *Free Flight Motion of Symmetric
//! Missiles*, BRL Report 1216, 1963, eq. 4.10; McCoy, *Modern Exterior Ballistics*, 1999,
//! eq. 10.47): the arms a fit of the pitch and yaw resolves give the spin. A non-spinning body
//! has `φ'_F = −φ'_S` (P = 0), a spinner two arms of unequal magnitude.
//!
//! The arms are found one at a time (matching pursuit): a scan of one complex arm
//! `K e^{(λ+iφ')s}` plus a constant over signed frequencies and the start's dampings, then, for
//! each of the best first arms, a scan of the second arm beside it; each pair is refined with both
//! frequencies free ([`super::refine_modes`]) and the best pair's `P` is the estimate, its σ from
//! the refinement's Gauss–Newton covariance scaled by the residual.

use super::{epicyclic_solve, Angles, Grid, C64};
use nalgebra::{DMatrix, DVector};

/// First arms kept from the single-arm scan (its best local minima).
const FIRST_ARMS: usize = 4;
/// Second arms kept beside each first arm.
const SECOND_ARMS: usize = 3;
/// Most spins (distinct gyroscopic terms) the start offers the 6-DoF race.
const SPIN_ALIASES: usize = 6;
/// A pair whose residual is within this factor of the best's is another spin candidate: an alias
/// of the clusters fits the angles within a few times the noise of the true pair (seen: 1.3× on a
/// clustered shot whose best pair was the alias).
const ALIAS_KEEP: f64 = 4.0;
/// The spin is taken from the motion only when its gyroscopic term is this many σ from zero
/// (a planar oscillation's `P` scatters about 0 with its σ; 5σ keeps a non-spinner's noise from
/// ever passing for a spin over the thousands of shots a campaign holds).
pub const SPIN_SIGNIFICANCE: f64 = 5.0;

/// The gyroscopic term the arms imply, per metre.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmsSpin {
    /// `P = φ'_F + φ'_S`, rad/m.
    pub p_gyro: f64,
    /// Its 1-σ, rad/m.
    pub sigma: f64,
    /// The fast and slow arms' turning rates, rad/m (fast: the larger magnitude).
    pub fast_rad_m: f64,
    /// Slow arm, rad/m.
    pub slow_rad_m: f64,
    /// Residual of the pair, rad² (sum of squares).
    pub ss: f64,
}

/// One arm `e^{(λ+iω)s}` scanned over frequency at each of the start's dampings, beside an
/// optional fixed arm (its values at the stations), with a constant; amplitudes solved linearly.
/// The exponentials are factored as in `super::EpicyclicScan`: `e^{λs}` once per damping, one
/// sin/cos per station and frequency (the scans are most of the spin's cost, and they run on every
/// shot without roll data or a given spin).
struct ArmScan<'a> {
    s: &'a [f64],
    xi: &'a [C64],
    /// `e^{λ_k s_i}` per damping, then station.
    decay: Vec<Vec<f64>>,
}

impl<'a> ArmScan<'a> {
    fn new(s: &'a [f64], xi: &'a [C64], lambdas: &[f64]) -> Self {
        let decay = lambdas
            .iter()
            .map(|l| s.iter().map(|si| (l * si).exp()).collect())
            .collect();
        ArmScan { s, xi, decay }
    }

    /// Residual at frequency `w` for each damping, beside `fixed` (a vanishing second column
    /// stands for no arm: the solver's Tikhonov floor regularises it).
    fn at(&self, w: f64, fixed: Option<&[C64]>) -> Vec<Option<f64>> {
        let turn: Vec<C64> = self
            .s
            .iter()
            .map(|si| C64::from_polar(1.0, w * si))
            .collect();
        let zero = C64::new(0.0, 0.0);
        let mut rows = vec![[zero; 2]; self.s.len()];
        self.decay
            .iter()
            .map(|d| {
                for (i, r) in rows.iter_mut().enumerate() {
                    let arm = turn[i] * d[i];
                    *r = match fixed {
                        Some(f) => [f[i], arm],
                        None => [arm, zero],
                    };
                }
                epicyclic_solve(&rows, self.xi).map(|(_, ss)| ss)
            })
            .collect()
    }
}

/// Signed scan frequencies: `−w_max … w_max` at the grid's resolution.
fn signed_frequencies(grid: &Grid) -> Vec<f64> {
    let n = ((grid.w_max / grid.dw).ceil() as usize).clamp(2, 20_000);
    (-(n as i64)..=n as i64)
        .map(|i| i as f64 * grid.w_max / n as f64)
        .collect()
}

/// Local minima `(ω, λ, ss)` of a scan over `ws` (best damping at each), best first, skipping
/// frequencies within a grid resolution of `avoid`.
fn scan(
    ws: &[f64],
    lambdas: &[f64],
    avoid: Option<f64>,
    dw: f64,
    ss: impl Fn(f64) -> Vec<Option<f64>>,
) -> Vec<(f64, f64, f64)> {
    let best: Vec<(f64, f64, f64)> = ws
        .iter()
        .map(|&w| {
            let mut b = (w, 0.0, f64::INFINITY);
            if avoid.is_some_and(|a| (a - w).abs() < dw) {
                return b;
            }
            for (&l, v) in lambdas.iter().zip(ss(w)) {
                if let Some(v) = v {
                    if v < b.2 {
                        b = (w, l, v);
                    }
                }
            }
            b
        })
        .collect();
    let mut minima: Vec<(f64, f64, f64)> = (0..best.len())
        .filter(|&i| {
            let c = best[i].2;
            c.is_finite()
                && (i == 0 || best[i - 1].2 >= c)
                && (i + 1 == best.len() || best[i + 1].2 >= c)
        })
        .map(|i| best[i])
        .collect();
    minima.sort_by(|a, b| a.2.total_cmp(&b.2));
    minima
}

/// 1-σ of `P` at `u`: Gauss–Newton covariance of the four nonlinear parameters (forward
/// differences), scaled by the residual variance over its degrees of freedom (2n real values less
/// four exponents and six real amplitude components).
fn sigma_p(s: &[f64], xi: &[C64], u: &[f64; 4]) -> Option<f64> {
    let r = super::vp_residual(s, xi, u)?;
    let dof = r.len().checked_sub(10).filter(|d| *d > 0)?;
    let span = s.last().copied().unwrap_or(1.0).max(1e-6);
    let h = 1e-6 / span;
    let mut j = DMatrix::zeros(r.len(), 4);
    for k in 0..4 {
        let mut u2 = *u;
        u2[k] += h;
        let r2 = super::vp_residual(s, xi, &u2)?;
        for i in 0..r.len() {
            j[(i, k)] = (r2[i] - r[i]) / h;
        }
    }
    let cov = j.tr_mul(&j).try_inverse()?;
    let var = DVector::from_column_slice(&r).norm_squared() / dof as f64;
    let v = cov[(3, 3)] * var;
    (v.is_finite() && v >= 0.0).then(|| v.sqrt())
}

/// The gyroscopic terms of the measured yaw motion, best first: the two-arm pairs over the
/// scans, refined with both frequencies free, one per distinct `P` (more than a grid resolution
/// apart), those whose residual is within [`ALIAS_KEEP`] of the best's. On clustered stations an
/// arm shifted by the clusters' alias describes the angles nearly as well; the 6-DoF race, which
/// also sees the swerve, decides. Empty when fewer than six stations measure both angles (a
/// pair's ten real unknowns) or no pair can be fitted.
pub(super) fn spin_from_arms(angles: &Angles, grid: &Grid) -> Vec<ArmsSpin> {
    let (s, xi) = (&angles.s, &angles.xi);
    if s.len() < 6 {
        return vec![];
    }
    let ws = signed_frequencies(grid);
    let lambdas = &grid.lambdas;
    let arms = ArmScan::new(s, xi, lambdas);
    let firsts = scan(&ws, lambdas, None, 0.0, |w| arms.at(w, None));
    let mut pairs: Vec<([f64; 4], f64)> = vec![];
    for &(w1, l1, _) in firsts.iter().take(FIRST_ARMS) {
        let e1 = C64::new(l1, w1);
        let first: Vec<C64> = s.iter().map(|&si| (e1 * si).exp()).collect();
        let seconds = scan(&ws, lambdas, Some(w1), grid.dw, |w| {
            arms.at(w, Some(&first))
        });
        for &(w2, l2, _) in seconds.iter().take(SECOND_ARMS) {
            let u0 = [l1, l2, 0.5 * (w1 - w2), w1 + w2];
            let m = super::refine_modes(s, xi, u0, true);
            let u = [m[0], m[2], 0.5 * (m[1] - m[3]), m[1] + m[3]];
            // A pair refined past the Nyquist limit of the closest stations is an alias.
            if m[1].abs().max(m[3].abs()) > 1.05 * grid.w_max {
                continue;
            }
            if let Some((_, ss)) = super::epicyclic_linear(s, xi, m[0], m[1], m[2], m[3]) {
                pairs.push((u, ss));
            }
        }
    }
    pairs.sort_by(|a, b| a.1.total_cmp(&b.1));
    let best_ss = pairs.first().map_or(0.0, |p| p.1);
    let mut out: Vec<ArmsSpin> = vec![];
    for (u, ss) in pairs {
        if out.len() >= SPIN_ALIASES || ss > ALIAS_KEEP * best_ss {
            break;
        }
        if out.iter().any(|a| (a.p_gyro - u[3]).abs() < grid.dw) {
            continue;
        }
        let Some(sigma) = sigma_p(s, xi, &u) else {
            continue;
        };
        let m = super::modes(&u);
        let (fast, slow) = match m[1].abs() >= m[3].abs() {
            true => (m[1], m[3]),
            false => (m[3], m[1]),
        };
        out.push(ArmsSpin {
            p_gyro: u[3],
            sigma,
            fast_rad_m: fast,
            slow_rad_m: slow,
            ss,
        });
    }
    out
}

impl ArmsSpin {
    /// Whether the arms say the body spins: the gyroscopic term advances the arms' mean phase by
    /// at least [`super::GYROSCOPIC_PHASE_MIN_RAD`] over the range and is [`SPIN_SIGNIFICANCE`]
    /// σ from zero.
    pub fn is_spin(&self, length_m: f64) -> bool {
        self.p_gyro.abs() * length_m >= super::GYROSCOPIC_PHASE_MIN_RAD
            && self.p_gyro.abs() >= SPIN_SIGNIFICANCE * self.sigma
    }
}
