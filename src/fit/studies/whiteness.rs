//! Coloured residuals: a whiteness test per channel and the covariance corrected for residual
//! autocorrelation.
//!
//! Output-error least squares assumes the residuals are white. When the model misses a systematic
//! part of the motion (a term left out) or the measurement errors are correlated from station to
//! station, the residuals are coloured and the usual `s²(JᵀJ)⁻¹` bounds are optimistic
//! (Morelli & Klein, "Determining the accuracy of maximum likelihood parameter estimates with
//! colored residuals", NASA CR-194893 / AIAA 95-3499, 1995; Klein & Morelli, *Aircraft System
//! Identification*, AIAA 2006, §6.4 and §5.5).
//!
//! **Whiteness test** (per channel, along the stations in order): the Ljung–Box portmanteau
//! statistic of the σ-weighted residuals
//! `Q = n(n+2) Σ_{k=1}^{h} ρ̂_k²/(n − k)`, `ρ̂_k = Σ_i e_i e_{i+k} / Σ_i e_i²` (mean removed),
//! which is χ²(h) for a white sequence (Ljung & Box, *Biometrika* 65(2), 1978, eq. 2.1;
//! Box, Jenkins & Reinsel, *Time Series Analysis*, 4th ed., §8.2.2). The lag count is
//! `h = clamp(n/5, 1, 10)` ([`max_lags`]). Its p-value comes from the statistic's distribution for
//! residuals of *this fit* under white noise ([`null_statistics`]), not from χ²(h). The fit's
//! residuals are declared not white when some
//! channel's p-value is below `α/n_channels` (Bonferroni over the channels, family-wise level α =
//! [`FAMILY_ALPHA`]).
//!
//! **Corrected covariance** (Morelli & Klein 1995, eq. 27; Klein & Morelli 2006, eq. 6.46): with
//! `e(i)` the vector of weighted residuals at station `i` and `J(i)` its Jacobian rows,
//! `Cov(θ̂) = M⁻¹ [Σ_i Σ_j J(i)ᵀ R̂(i − j) J(j)] M⁻¹`, `M = Σ_i J(i)ᵀ J(i)`,
//! `R̂(k) = (1/N) Σ_i e(i) e(i + k)ᵀ` (cross-channel terms included, unmeasured cells as zero).
//! The lag sum is truncated at `L = max(1, ⌊4(N/100)^{2/9}⌋)` stations (Newey & West, *Rev. Econ.
//! Stud.* 61(4), 1994, their rule for the Bartlett kernel) with Bartlett weights
//! `1 − |k|/(L + 1)`, which keep the bracket positive semi-definite (Newey & West, *Econometrica*
//! 55(3), 1987) where the unweighted sum of noisy sample autocorrelations need not be. A short
//! `L` matters here: the residuals of a fit are orthogonal to its Jacobian columns, which vary
//! smoothly along the stations, so long lags of `R̂` bias the bracket low (measured on REF-CAP-01:
//! `L = N/4 = 12` gave 0.57 σ for the drag terms of a correct model). `R̂` is scaled by
//! `m/(m − n)` (m residuals, n parameters) so that for white residuals the result is the usual
//! χ²_ν-scaled covariance. Its square-root diagonal is `sigma_colored`.

use crate::fit::build::at_solution::{at_solution, chosen_config, AtSolution};
use crate::fit::config::FitConfig;
use crate::fit::core::problem::ParamKind;
use crate::fit::core::uncertainty::covariance;
use crate::fit::result::studies::{ChannelWhiteness, Whiteness};
use crate::fit::result::{FitResult, Flag};
use crate::input::Channel;
use crate::input::Shot;
use nalgebra::DMatrix;

/// Family-wise false-alarm level of the whiteness flag over all channels of a fit: 5 % (so that
/// correct-model fits are flagged in about one in twenty shots).
pub const FAMILY_ALPHA: f64 = 0.05;

/// Fewest residuals in a channel for the test to be run (below it `ρ̂_k` is too noisy to mean
/// anything: at n = 8 its standard error is already 0.35).
pub const MIN_RESIDUALS: usize = 8;

/// White-noise vectors of the null distribution: resolution 1/2000 = 5e-4, 20× below the
/// per-channel level of 0.01.
pub const NULL_REPLICAS: usize = 2000;

/// Ljung–Box statistics of each tested channel for [`NULL_REPLICAS`] residual vectors of white
/// noise projected through the fit, `e = (I − J(JᵀJ)⁻¹Jᵀ)ε`, `ε ~ N(0, I)`: the null distribution
/// of the statistic for *fit residuals*, which the χ²(h) of Ljung & Box (derived for ARMA
/// residuals) does not give here — a fit of ~10 parameters to ~50 stations in clusters leaves
/// residuals correlated along the stations even when the noise is white (measured: the χ²(h)
/// p-value flagged 25–35 % of correct-model capsule twins). The same reasoning gives exact tests
/// for regression residuals (Durbin & Watson, *Biometrika* 37, 1950). Fixed seed: deterministic.
fn null_statistics(
    sol: &AtSolution,
    index: &[usize],
    hinv: &DMatrix<f64>,
    tested: &[Channel],
) -> Vec<Vec<f64>> {
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};
    let blk = &sol.problem.blocks[0];
    let m = sol.problem.n_data_residuals();
    let full = sol.lin.dense_jacobian(sol.problem.n_params());
    let j = DMatrix::from_fn(m, index.len(), |r, c| full[(r, index[c])]);
    let rows: Vec<Vec<usize>> = tested
        .iter()
        .map(|c| (0..m).filter(|&r| blk.cells[r].channel == *c).collect())
        .collect();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x5EED_0010);
    let mut out = vec![Vec::with_capacity(NULL_REPLICAS); tested.len()];
    for _ in 0..NULL_REPLICAS {
        let eps = nalgebra::DVector::from_fn(m, |_, _| StandardNormal.sample(&mut rng));
        let d = hinv * j.tr_mul(&eps);
        let e = &eps - &j * d;
        for (k, rs) in rows.iter().enumerate() {
            let seq: Vec<f64> = rs.iter().map(|&r| e[r]).collect();
            out[k].push(ljung_box(&seq, max_lags(seq.len())).0);
        }
    }
    out
}

/// Lags of the Ljung–Box statistic for a sequence of `n`: `clamp(n/5, 1, 10)` (the common rule
/// `min(10, n/5)`; Hyndman & Athanasopoulos, *Forecasting: Principles and Practice*, §5.4).
pub fn max_lags(n: usize) -> usize {
    (n / 5).clamp(1, 10)
}

/// Lag truncation of the corrected covariance for `n` stations: `max(1, ⌊4(n/100)^{2/9}⌋)`
/// (Newey & West 1994).
pub fn covariance_lags(n: usize) -> usize {
    ((4.0 * (n as f64 / 100.0).powf(2.0 / 9.0)).floor() as usize).max(1)
}

/// Ljung–Box statistic of `e` (mean removed) with `h` lags, and its lag-1 autocorrelation.
pub fn ljung_box(e: &[f64], h: usize) -> (f64, f64) {
    let n = e.len();
    let m = e.iter().sum::<f64>() / n as f64;
    let d: Vec<f64> = e.iter().map(|v| v - m).collect();
    let c0: f64 = d.iter().map(|v| v * v).sum();
    if c0 <= 0.0 {
        return (0.0, 0.0);
    }
    let rho = |k: usize| (0..n - k).map(|i| d[i] * d[i + k]).sum::<f64>() / c0;
    let nf = n as f64;
    let q = nf
        * (nf + 2.0)
        * (1..=h.min(n - 1))
            .map(|k| rho(k).powi(2) / (nf - k as f64))
            .sum::<f64>();
    (q, rho(1))
}

pub use crate::numeric::{chi2_sf, gamma_q};

/// Test the residuals of a solution and compute the corrected σ of every free parameter
/// (indexed like `sol.problem.params`; `None` for parameters at a bound or undetermined).
pub fn assess(sol: &AtSolution) -> (Whiteness, Vec<Option<f64>>) {
    let blk = &sol.problem.blocks[0];
    let n_st = blk.times_s.len();
    let n = sol.problem.n_params();
    let m = sol.problem.n_data_residuals();
    // Per channel: the residual sequence along the stations.
    let mut seqs: Vec<Vec<f64>> = vec![vec![]; 6];
    for (row, c) in blk.cells.iter().enumerate() {
        seqs[c.channel.index()].push(sol.lin.r[row]);
    }
    let tested: Vec<Channel> = Channel::ALL
        .into_iter()
        .filter(|c| seqs[c.index()].len() >= MIN_RESIDUALS)
        .collect();
    let alpha_channel = FAMILY_ALPHA / tested.len().max(1) as f64;
    let lags = covariance_lags(n_st);
    // Station-indexed residual vectors and Jacobian rows (zero where unmeasured).
    let jac = sol.lin.dense_jacobian(n);
    let mut e = DMatrix::<f64>::zeros(n_st, 6);
    let mut js: Vec<DMatrix<f64>> = vec![DMatrix::zeros(6, n); n_st];
    for (row, c) in blk.cells.iter().enumerate() {
        e[(c.time_index, c.channel.index())] = sol.lin.r[row];
        for k in 0..n {
            js[c.time_index][(c.channel.index(), k)] = jac[(row, k)];
        }
    }
    let dof_scale = if m > n {
        m as f64 / (m - n) as f64
    } else {
        1.0
    };
    let mut middle = DMatrix::<f64>::zeros(n, n);
    for lag in 0..=lags.min(n_st - 1) {
        // R̂(lag) = (1/N) Σ_i e(i) e(i+lag)ᵀ.
        let mut r = DMatrix::<f64>::zeros(6, 6);
        for i in 0..n_st - lag {
            for a in 0..6 {
                for b in 0..6 {
                    r[(a, b)] += e[(i, a)] * e[(i + lag, b)];
                }
            }
        }
        let w = 1.0 - lag as f64 / (lags as f64 + 1.0);
        r *= w * dof_scale / n_st as f64;
        for i in 0..n_st - lag {
            let t = js[i].transpose() * &r * &js[i + lag];
            if lag == 0 {
                middle += t;
            } else {
                middle += &t + t.transpose();
            }
        }
    }
    let (h, _) = sol.lin.normal_equations(n);
    if sol.lin.n_prior > 0 {
        // The priors' information is white (stated σ's, one row each): it enters the middle as
        // it is, `M⁻¹(Jᵀ R̂ J + H_p)M⁻¹`.
        middle += &h - sol.lin.data_only().normal_equations(n).0;
    }
    let index: Vec<usize> = (0..n)
        .filter(|&i| !sol.problem.params[i].at_bound(sol.p[i]))
        .collect();
    let cov = covariance(&h, &index, 1.0);
    let sub = DMatrix::from_fn(index.len(), index.len(), |a, b| {
        middle[(index[a], index[b])]
    });
    let corrected = &cov.crb * sub * &cov.crb;
    let null = null_statistics(sol, &index, &cov.crb, &tested);
    let channels: Vec<ChannelWhiteness> = tested
        .iter()
        .zip(&null)
        .map(|(c, qs)| {
            let e = &seqs[c.index()];
            let h = max_lags(e.len());
            let (q, rho1) = ljung_box(e, h);
            let exceed = qs.iter().filter(|&&v| v >= q).count();
            let p_value = (1 + exceed) as f64 / (1 + qs.len()) as f64;
            ChannelWhiteness {
                channel: c.column().to_string(),
                n: e.len(),
                lags: h,
                rho1,
                q,
                p_value,
                p_value_asymptotic: chi2_sf(q, h),
                white: p_value >= alpha_channel,
            }
        })
        .collect();
    let white = channels.iter().all(|c| c.white);
    let mut sig = vec![None; n];
    for (a, &i) in index.iter().enumerate() {
        let v = corrected[(a, a)];
        if v.is_finite() && v >= 0.0 && cov.crb[(a, a)] > 0.0 {
            sig[i] = Some(v.sqrt());
        }
    }
    (
        Whiteness {
            test: format!(
                "Ljung–Box on the weighted residuals along the stations, per channel at α = {:.4} (family-wise {FAMILY_ALPHA} over {} channels), p-value from {NULL_REPLICAS} white-noise residual vectors projected through the fit (I − J(JᵀJ)⁻¹Jᵀ); corrected covariance M⁻¹[ΣΣ Jᵀ R̂ J]M⁻¹ (Morelli & Klein, AIAA 95-3499) with Bartlett weights to L = {lags} stations",
                alpha_channel,
                tested.len()
            ),
            alpha: FAMILY_ALPHA,
            alpha_channel,
            channels,
            white,
            covariance_lags: lags,
        },
        sig,
    )
}

/// The whiteness test of a finished fit of `shot` with `config`, as `rangefit fit` and a campaign
/// with `whiteness = true` give it: the problem rebuilt at the solution with the configuration of
/// the model the fit chose (a selection changes the free terms), then [`annotate`]. Returns that
/// configuration (the Monte Carlo refits use it). A fit whose model cannot be simulated at its
/// solution is left as it is.
pub fn test_fit(shot: &Shot, config: &FitConfig, fit: &mut FitResult) -> FitConfig {
    let used = chosen_config(config, fit);
    if let Some(sol) = at_solution(shot, &used, fit) {
        annotate(fit, &sol);
    }
    used
}

/// Add the whiteness block, `sigma_colored` of each free term and, when the residuals are not
/// white, a `colored_residuals` flag with the remedy, to `fit`.
pub fn annotate(fit: &mut FitResult, sol: &AtSolution) {
    let (w, sig) = assess(sol);
    for (i, p) in sol.problem.params.iter().enumerate() {
        if let ParamKind::Aero(k) = p.kind {
            if let Some(c) = fit.coefficients.iter_mut().find(|c| c.key == k.key()) {
                c.sigma_colored = sig[i];
            }
        }
    }
    if !w.white {
        let bad: Vec<String> = w
            .channels
            .iter()
            .filter(|c| !c.white)
            .map(|c| format!("{} (ρ₁ = {:+.2}, p = {:.1e})", c.channel, c.rho1, c.p_value))
            .collect();
        let ratio = fit
            .coefficients
            .iter()
            .filter_map(|c| Some(c.sigma_colored? / c.sigma?))
            .fold(0.0f64, f64::max);
        fit.flags.push(Flag {
            kind: crate::fit::FlagKind::ColoredResiduals,
            message: format!(
                "residuals are not white in {}: the model misses a systematic part of the motion or the measurement errors are correlated, and the covariance σ's are optimistic (sigma_colored is up to {ratio:.2}× sigma); quote sigma_colored, and try more terms (rangefit fit --select) or look for a station-to-station error pattern",
                bad.join(", ")
            ),
        });
    }
    fit.whiteness = Some(w);
}
