//! Monte Carlo σ by parametric bootstrap (Efron & Tibshirani, *An Introduction to the Bootstrap*,
//! 1993, §6.5; Klein & Morelli, *Aircraft System Identification*, AIAA 2006, §6.5).
//!
//! The fitted model is the truth of the replicas: each replica of the shot keeps its stations,
//! times, σ's and measured cells, and its values are the fitted model's values at the stations
//! (measured − residual of the fit, i.e. the fitted trajectory itself) plus Gaussian noise of
//! standard deviation `σ_i √χ²_ν` for each cell, `σ_i` the cell's stated σ (row, shot or facility)
//! and `χ²_ν = χ²/(m − n)` the fit's reduced χ² (m residuals, n free parameters): the noise model
//! of the covariance σ itself (Klein & Morelli 2006, eq. 6.33: `s² (JᵀWJ)⁻¹` with
//! `s² = χ²/(m − n)`), so that a difference between `sigma_mc` and `sigma` shows what the
//! linearised covariance misses (non-linearity, bounds, failed refits), not the sampling error
//! of a noise estimate. (A per-channel residual RMS — the first version — is such an estimate:
//! over 40–50 stations its 5–95 % range on twins of the reference finner was 0.38–0.60 mm for a
//! true 0.5 mm, and it ignores per-row σ's.) Each replica is refitted from the
//! automatic start with the same configuration (and the fit's `M_ref`); per free term the mean,
//! the bias (mean − fitted value) and the standard deviation `sigma_mc` of the converged refits
//! are reported beside the covariance σ of the fit.
//!
//! Determinism: replica `k` draws from `ChaCha8Rng::seed_from_u64(seed)` on stream `k`
//! (`set_stream`), in station order and channel order `x, y, z, pitch, yaw, roll`, one draw per
//! measured cell; the replicas are collected in order, so the block is identical whatever the
//! number of threads.

use crate::fit::config::FitConfig;
use crate::fit::result::studies::{MonteCarlo, MonteCarloTerm, RefitFailure};
use crate::fit::result::FitResult;
use crate::fit::single::fit_shot;
use crate::input::{Channel, Shot};
use crate::physics::frames::wrap_pi;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use rayon::prelude::*;

/// Settings of a Monte Carlo run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MonteCarloSettings {
    /// Replicas.
    pub n: usize,
    /// Seed of the noise.
    pub seed: u64,
    /// Threads (rayon); 0 = rayon's default (all cores).
    pub jobs: usize,
}

/// Fewest replicas: a standard deviation needs two.
pub const MIN_REPLICAS: usize = 2;

impl MonteCarloSettings {
    /// At least [`MIN_REPLICAS`] replicas.
    pub fn validate(&self) -> Result<(), crate::input::SettingError> {
        if self.n < MIN_REPLICAS {
            return Err(crate::input::SettingError::new(
                "monte_carlo",
                format!(
                    "need at least {MIN_REPLICAS} replicas for a standard deviation, found {}",
                    self.n
                ),
            ));
        }
        Ok(())
    }
}

/// Scale of the stated σ's in the replicas: `√χ²_ν = √(χ²/(m − n))`, the factor the
/// covariance σ carries (1 when undefined: no degrees of freedom or no finite χ²).
fn noise_scale(fit: &FitResult) -> f64 {
    if fit.dof > 0 && fit.chi2.is_finite() && fit.chi2 > 0.0 {
        (fit.chi2 / fit.dof as f64).sqrt()
    } else {
        1.0
    }
}

/// Noise of the replicas per channel for the block (mm, deg): the RMS over the channel's measured
/// cells of `σ_i √χ²_ν`; `None` for a channel not measured.
fn noise_out(shot: &Shot, fit: &FitResult) -> [Option<f64>; 6] {
    let k = noise_scale(fit);
    let mut out = [None; 6];
    for c in Channel::ALL {
        let i = c.index();
        let s: Vec<f64> = shot
            .observations
            .iter()
            .filter(|o| o.values[i].is_some())
            .map(|o| o.sigma[i])
            .collect();
        if s.is_empty() {
            continue;
        }
        let rms = (s.iter().map(|v| v * v).sum::<f64>() / s.len() as f64).sqrt() * k;
        out[i] = Some(if c.is_angle() {
            rms.to_degrees()
        } else {
            1000.0 * rms
        });
    }
    out
}

/// Replica `k` of `shot`: the fitted model's values plus noise. `None` when the fit has no
/// per-station residuals (it was not simulated).
pub fn replica(shot: &Shot, fit: &FitResult, seed: u64, k: u64) -> Option<Shot> {
    if fit.stations.len() != shot.observations.len() {
        return None;
    }
    let scale = noise_scale(fit);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(k);
    let mut out = shot.clone();
    out.id = format!("{}-MC{k:04}", shot.id);
    for (o, st) in out.observations.iter_mut().zip(&fit.stations) {
        for c in Channel::ALL {
            let i = c.index();
            let (Some(v), Some(res)) = (o.values[i], st.residual[i]) else {
                continue;
            };
            let unit = if c.is_angle() {
                1f64.to_degrees()
            } else {
                1000.0
            };
            let model = v - res / unit;
            let draw: f64 = StandardNormal.sample(&mut rng);
            let y = model + o.sigma[i] * scale * draw;
            o.values[i] = Some(if c.is_angle() { wrap_pi(y) } else { y });
        }
    }
    Some(out)
}

/// Offset of the seed of the priors' draws from the cells' (a stream of its own, so that a fit
/// without priors draws what it always did).
const PRIOR_SEED_OFFSET: u64 = 0x9E37_79B9_7F4A_7C15;

/// The configuration of replica `k` of a fit with priors: each prior's value drawn about the
/// fitted model's value of it with the prior's σ (the priors are data of the fit, and the
/// bootstrap redraws all its data: without it `sigma_mc` would leave out the priors' part). Drawn
/// from `ChaCha8Rng::seed_from_u64(seed + PRIOR_SEED_OFFSET)` on stream `k`, in prior order. A prior
/// the fit does not list (a stage held all its terms) keeps its value.
pub fn replica_config(config: &FitConfig, fit: &FitResult, seed: u64, k: u64) -> FitConfig {
    let mut out = config.clone();
    if out.priors.is_empty() {
        return out;
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed.wrapping_add(PRIOR_SEED_OFFSET));
    rng.set_stream(k);
    for q in &mut out.priors {
        let draw: f64 = StandardNormal.sample(&mut rng);
        let label = q.label();
        if let Some(e) = fit
            .priors
            .iter()
            .find(|e| e.name == label && e.source == q.source)
        {
            q.value = e.posterior + q.sigma * draw;
        }
    }
    out
}

/// Factor from the median absolute deviation to the σ of a Gaussian, `1/Φ⁻¹(3/4)`.
const MAD_TO_SIGMA: f64 = 1.4826;

/// Median of `v` (sorted in place); NaN when empty.
fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    match n {
        0 => f64::NAN,
        _ if n % 2 == 1 => v[n / 2],
        _ => 0.5 * (v[n / 2 - 1] + v[n / 2]),
    }
}

/// `1.4826 × MAD` of `xs` (`None` with fewer than two values).
fn robust_sigma(xs: &[f64]) -> Option<f64> {
    if xs.len() < 2 {
        return None;
    }
    let m = median(&mut xs.to_vec());
    let mut dev: Vec<f64> = xs.iter().map(|x| (x - m).abs()).collect();
    Some(MAD_TO_SIGMA * median(&mut dev))
}

/// Run the parametric bootstrap of `fit` (a fit of `shot` with `config`). `tick` is called once
/// per finished replica (for a progress bar). `Err` only when the thread pool cannot be built.
pub fn monte_carlo(
    shot: &Shot,
    config: &FitConfig,
    fit: &FitResult,
    settings: MonteCarloSettings,
    tick: &(dyn Fn() + Sync),
) -> Result<MonteCarlo, rayon::ThreadPoolBuildError> {
    let t0 = std::time::Instant::now();
    let mut cfg = config.clone();
    cfg.mach_ref = Some(fit.mach_ref);
    let keys: Vec<(String, f64, Option<f64>)> = fit
        .coefficients
        .iter()
        .filter(|c| !c.fixed)
        .map(|c| (c.key.clone(), c.value, c.sigma))
        .collect();
    let run = |k: usize| -> Option<Result<Vec<f64>, RefitFailure>> {
        let rep = replica(shot, fit, settings.seed, k as u64)?;
        let r = fit_shot(&rep, &replica_config(&cfg, fit, settings.seed, k as u64));
        tick();
        let failure = |status, message: String, start: String, reduced_chi2| RefitFailure {
            replica: k,
            status,
            message,
            start,
            reduced_chi2,
        };
        let r = match r {
            Ok(r) => r,
            Err(e) => return Some(Err(failure(None, e.to_string(), String::new(), None))),
        };
        if !r.status.is_success() {
            let start = r
                .start
                .candidates
                .get(r.start.winner)
                .map(|c| c.label.clone())
                .unwrap_or_default();
            return Some(Err(failure(
                Some(r.status),
                r.message.clone(),
                start,
                Some(r.reduced_chi2),
            )));
        }
        keys.iter()
            .map(|(key, _, _)| r.term(key).map(|c| c.value))
            .collect::<Option<Vec<f64>>>()
            .map(Ok)
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(settings.jobs)
        .build()?;
    let results: Vec<Option<Result<Vec<f64>, RefitFailure>>> =
        pool.install(|| (0..settings.n).into_par_iter().map(run).collect());
    let ok: Vec<&Vec<f64>> = results.iter().flatten().flatten().collect();
    let failures: Vec<RefitFailure> = results
        .iter()
        .flatten()
        .filter_map(|r| r.as_ref().err().cloned())
        .collect();
    let terms = keys
        .iter()
        .enumerate()
        .map(|(j, (key, value, sigma))| {
            let xs: Vec<f64> = ok.iter().map(|v| v[j]).collect();
            let nf = xs.len() as f64;
            let mean = xs.iter().sum::<f64>() / nf;
            let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (nf - 1.0);
            MonteCarloTerm {
                key: key.clone(),
                value: *value,
                mean,
                bias: mean - value,
                sigma_mc: var.sqrt(),
                sigma_robust: robust_sigma(&xs),
                sigma: *sigma,
                samples: xs,
            }
        })
        .collect();
    Ok(MonteCarlo {
        n: settings.n,
        converged: ok.len(),
        seed: settings.seed,
        noise: noise_out(shot, fit),
        terms,
        failures,
        elapsed_s: t0.elapsed().as_secs_f64(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The MAD σ of a sample with one wild value stays at the σ of the rest.
    #[test]
    fn robust_sigma_ignores_an_outlier() {
        let xs = [-1.0, -0.5, 0.0, 0.5, 1.0, 100.0];
        // Median 0.25; absolute deviations 1.25, 0.75, 0.25, 0.25, 0.75, 99.75 → MAD 0.75.
        let s = robust_sigma(&xs).unwrap();
        assert!((s - MAD_TO_SIGMA * 0.75).abs() < 1e-12, "{s}");
        assert!(robust_sigma(&[1.0]).is_none());
    }
}
