//! Monte Carlo σ by parametric bootstrap (Efron & Tibshirani, *An Introduction to the Bootstrap*,
//! 1993, §6.5; Klein & Morelli, *Aircraft System Identification*, AIAA 2006, §6.5).
//!
//! The fitted model is the truth of the replicas: each replica of the shot keeps its stations,
//! times, σ's and measured cells, and its values are the fitted model's values at the stations
//! (measured − residual of the fit, i.e. the fitted trajectory itself) plus Gaussian noise with
//! the residual RMS of each channel, inflated by `√(m/(m − n))` (m residuals, n free parameters:
//! fit residuals are smaller than the errors by about that factor — the "modified residuals" of
//! Davison & Hinkley, *Bootstrap Methods and their Application*, 1997, §6.2.3), as standard
//! deviation. Each replica is refitted from the
//! automatic start with the same configuration (and the fit's `M_ref`); per free term the mean,
//! the bias (mean − fitted value) and the standard deviation `sigma_mc` of the converged refits
//! are reported beside the covariance σ of the fit.
//!
//! Determinism: replica `k` draws from `ChaCha8Rng::seed_from_u64(seed)` on stream `k`
//! (`set_stream`), in station order and channel order `x, y, z, pitch, yaw, roll`, one draw per
//! measured cell; the replicas are collected in order, so the block is identical whatever the
//! number of threads.

use super::config::FitConfig;
use super::identify::fit_shot;
use super::result::FitResult;
use crate::input::{Channel, Shot};
use crate::physics::frames::wrap_pi;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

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

/// Read a number written as `null` (serde_json writes NaN so, e.g. the σ of fewer than two
/// converged refits) back as NaN.
fn nan_if_null<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Option::<f64>::deserialize(d).map(|v| v.unwrap_or(f64::NAN))
}

/// One term of the Monte Carlo block.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MonteCarloTerm {
    /// Term key (`Cm.a1`).
    pub key: String,
    /// Fitted value (the truth of the replicas).
    pub value: f64,
    /// Mean over the converged refits.
    #[serde(deserialize_with = "nan_if_null")]
    pub mean: f64,
    /// `mean − value`.
    #[serde(deserialize_with = "nan_if_null")]
    pub bias: f64,
    /// Standard deviation over the converged refits.
    #[serde(deserialize_with = "nan_if_null")]
    pub sigma_mc: f64,
    /// The fit's covariance σ (χ²_ν-scaled), for comparison.
    pub sigma: Option<f64>,
    /// Every converged refit's estimate, replica order (for the histogram).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub samples: Vec<f64>,
}

/// The `monte_carlo` block of a fit result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MonteCarlo {
    /// Replicas.
    pub n: usize,
    /// Replicas whose refit converged.
    pub converged: usize,
    /// Seed.
    pub seed: u64,
    /// Noise standard deviation per channel (x_mm, y_mm, z_mm, pitch_deg, yaw_deg, roll_deg;
    /// null = not measured): the fit's residual RMS × √(m/(m − n)).
    pub noise: [Option<f64>; 6],
    /// Per free term.
    pub terms: Vec<MonteCarloTerm>,
    /// Wall time of the run, s.
    pub elapsed_s: f64,
}

/// Degrees-of-freedom inflation `√(m/(m − n))` of the residual RMS (1 when undefined).
fn dof_inflation(fit: &FitResult) -> f64 {
    if fit.n_residuals > fit.n_free {
        (fit.n_residuals as f64 / (fit.n_residuals - fit.n_free) as f64).sqrt()
    } else {
        1.0
    }
}

/// Noise of the replicas per channel (mm, deg): the residual RMS times [`dof_inflation`].
fn noise_out(fit: &FitResult) -> [Option<f64>; 6] {
    let r = &fit.residual_rms;
    let k = dof_inflation(fit);
    [r.x_mm, r.y_mm, r.z_mm, r.pitch_deg, r.yaw_deg, r.roll_deg].map(|v| v.map(|x| x * k))
}

/// Noise of the replicas per channel, SI (m, rad).
fn noise_si(fit: &FitResult) -> [Option<f64>; 6] {
    let r = noise_out(fit);
    let mm = |v: Option<f64>| v.map(|x| x / 1000.0);
    let deg = |v: Option<f64>| v.map(f64::to_radians);
    [
        mm(r[0]),
        mm(r[1]),
        mm(r[2]),
        deg(r[3]),
        deg(r[4]),
        deg(r[5]),
    ]
}

/// Replica `k` of `shot`: the fitted model's values plus noise. `None` when the fit has no
/// per-station residuals (it was not simulated).
pub fn replica(shot: &Shot, fit: &FitResult, seed: u64, k: u64) -> Option<Shot> {
    if fit.stations.len() != shot.observations.len() {
        return None;
    }
    let noise = noise_si(fit);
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
            let s = noise[i].unwrap_or(o.sigma[i]);
            let y = model + s * draw;
            o.values[i] = Some(if c.is_angle() { wrap_pi(y) } else { y });
        }
    }
    Some(out)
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
    let run = |k: usize| -> Option<Vec<f64>> {
        let rep = replica(shot, fit, settings.seed, k as u64)?;
        let r = fit_shot(&rep, &cfg).ok();
        tick();
        let r = r?;
        if !r.status.is_success() {
            return None;
        }
        keys.iter()
            .map(|(key, _, _)| r.term(key).map(|c| c.value))
            .collect()
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(settings.jobs)
        .build()?;
    let results: Vec<Option<Vec<f64>>> =
        pool.install(|| (0..settings.n).into_par_iter().map(run).collect());
    let ok: Vec<&Vec<f64>> = results.iter().flatten().collect();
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
                sigma: *sigma,
                samples: xs,
            }
        })
        .collect();
    Ok(MonteCarlo {
        n: settings.n,
        converged: ok.len(),
        seed: settings.seed,
        noise: noise_out(fit),
        terms,
        elapsed_s: t0.elapsed().as_secs_f64(),
    })
}
