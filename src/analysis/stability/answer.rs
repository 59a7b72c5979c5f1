//! The limit-cycle question with its probability (issue 24): per Mach number, is there a zero of
//! ξ(A, M) in the stated amplitude range `(0, up_to]`, where, and of which kind — answered from the
//! coefficient distribution, not from the sign of a point estimate.
//!
//! ## Method
//!
//! ξ is linear in the fitted terms (module page of [`super`]): `ξ(A, M) = Σ_j w_j(A, M) c_j`. The
//! terms are drawn from their Gaussian distribution `c ~ N(ĉ, Σ)` — the fit's covariance, or a
//! group's total covariance with the shot-to-shot scatter when the source is a group taken with
//! `uncertainty = "total"` — as `c_s = ĉ + L z_s`, `L = V Λ^{1/2}` from the symmetric eigen
//! decomposition of `Σ` (robust where `Σ` is singular: held terms have zero rows), `z_s` standard
//! normal from `ChaCha8Rng` seeded by the user's seed, sample `s` on stream `s`. On an amplitude
//! grid of [`ANSWER_STEP_DEG`] over `(0, up_to]`, each sample's ξ is `W ĉ + (W L) z_s`; its sign
//! changes are its limit cycles (linear interpolation inside a grid step; stable where ξ falls
//! through zero). This is the Monte Carlo propagation of GUM Supplement 1 (JCGM 101:2008, §7),
//! exact in the distribution of the terms (no linearisation of the root).
//!
//! - `p_cycle`: the fraction of samples with at least one zero in `(0, up_to]`.
//! - The answer: `none` when `1 − p_cycle ≥` [`DECIDED_PROBABILITY`], `cycle` when `p_cycle ≥` it,
//!   `undetermined` otherwise.
//! - `decided_up_to_deg`: the largest grid amplitude `A` at which the number of zeros in `(0, A]`
//!   is the same in ≥ [`DECIDED_PROBABILITY`] of the samples — the amplitude up to which the data
//!   decide the question.
//! - `cycles`: the most frequent pattern of zeros (their number and kinds, in amplitude order)
//!   among the samples with any; per zero, the 5, 50 and 95 % points of its amplitude over the
//!   samples of that pattern, and the pattern's probability.
//!
//! The delta method (implicit-function σ of [`super::StabilityModel::limit_cycles`]) is reported
//! beside each sampled cycle whose kind matches the point estimate's (`delta_p05`, `delta_p95`,
//! `A* ∓ 1.645 σ`); it is accurate when `σ_A` is small against the curvature of ξ in A, i.e. when
//! the point estimate has the cycle and `p_cycle` is near 1 — where the tests compare the two.
//! Existence (`p_cycle`, `none`, `decided_up_to_deg`) is always from the samples: the delta method
//! cannot say whether a zero exists.

use super::source::StabilitySource;
use super::{LimitCycle, SCAN_MIN_RAD};
use nalgebra::{DMatrix, DVector, SymmetricEigen};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Probability at which the question counts as decided (0.95: the "≥ 95 %").
pub const DECIDED_PROBABILITY: f64 = 0.95;
/// Default amplitude range of the question: the largest measured α_t times this (half as far
/// again as the data reached: beyond that a polynomial's extrapolation is the model's, not the
/// data's; `--up-to` asks further).
pub const DEFAULT_UP_TO_FACTOR: f64 = 1.5;
/// Largest amplitude of the question, deg (the scan's range, [`super::SCAN_MAX_RAD`]).
pub const UP_TO_MAX_DEG: f64 = 90.0;
/// Smallest default amplitude range, deg (a fit whose stations stayed below 1° still asks up to
/// 1°: below any capsule's interesting amplitude).
pub const UP_TO_MIN_DEG: f64 = 1.0;
/// Default number of coefficient samples (the binomial σ of a probability near the 0.05 threshold
/// is √(0.05·0.95/4000) ≈ 0.0034, and the 5 % point of an amplitude rests on 200 samples).
pub const DEFAULT_SAMPLES: usize = 4000;
/// Fewest coefficient samples: 100 put 5 samples beyond each of the 5 and 95 % points.
pub const MIN_SAMPLES: usize = 100;
/// Amplitude step of the sampled scan, deg (0.05°, as [`super::SCAN_POINTS`]; a zero is placed by
/// linear interpolation inside a step, far finer than any amplitude's spread).
pub const ANSWER_STEP_DEG: f64 = 0.05;
/// Normal quantile of the 5 and 95 % points of the delta-method interval.
pub const Z_90: f64 = 1.644_853_626_951_472_2;
/// Eigenvalues of the covariance below this fraction of the largest are dropped from the sampling
/// factor (1e-14: rounding of a singular covariance, far below any real variance).
pub const EIGEN_FLOOR: f64 = 1e-14;

/// How the question is asked.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct QuestionSettings {
    /// Amplitude range `(0, up_to]` of the question, deg (`None`: the largest measured α_t times
    /// [`DEFAULT_UP_TO_FACTOR`]).
    pub up_to_deg: Option<f64>,
    /// Coefficient samples.
    pub samples: usize,
    /// Seed of the samples.
    pub seed: u64,
}

impl Default for QuestionSettings {
    fn default() -> Self {
        QuestionSettings {
            up_to_deg: None,
            samples: DEFAULT_SAMPLES,
            seed: 0,
        }
    }
}

/// The question as asked (the JSON `limit_cycle_question`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Question {
    /// Amplitude range `(0, up_to]`, deg.
    pub up_to_deg: f64,
    /// How it was chosen: `"data"` (largest measured α_t × `factor`) or `"user"` (`--up-to`).
    pub up_to_from: String,
    /// The factor on the largest measured α_t (for `"data"`).
    pub factor: f64,
    /// Coefficient samples.
    pub samples: usize,
    /// Seed of the samples.
    pub seed: u64,
    /// Probability at which an answer counts as decided.
    pub decided_probability: f64,
    /// The amplitudes are about a trim (the data's amplitude is then the largest measured
    /// distance from it, [`StabilitySource::amplitude_covered_deg`]).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub about_trim: bool,
}

/// The answer at one Mach number.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Answer {
    /// At least one limit cycle in the range with probability ≥ [`DECIDED_PROBABILITY`].
    Cycle,
    /// No limit cycle in the range with probability ≥ [`DECIDED_PROBABILITY`].
    None,
    /// Neither.
    Undetermined,
}

/// One limit cycle of the most frequent pattern.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CycleAnswer {
    /// Its amplitude, deg: the point estimate's zero when the point estimate has this pattern,
    /// else the sampled median.
    pub amplitude_deg: f64,
    /// Stable (ξ falls through zero).
    pub stable: bool,
    /// 5 % point of the sampled amplitude, deg.
    pub p05: f64,
    /// Median, deg.
    pub p50: f64,
    /// 95 % point, deg.
    pub p95: f64,
    /// Probability of the pattern this cycle belongs to.
    pub probability: f64,
    /// The delta method's 5 % point `A* − 1.645 σ`, deg (when the point estimate has the pattern).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub delta_p05: Option<f64>,
    /// The delta method's 95 % point `A* + 1.645 σ`, deg.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub delta_p95: Option<f64>,
    /// Its median lies above the largest measured α_t, or the Mach outside the stations'.
    pub extrapolated: bool,
}

/// The answer at one Mach number (an entry of the JSON `limit_cycles_answer`), e.g.
/// "undetermined above 7.0°: P(cycle below 30.0°) = 0.62".
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LimitCycleAnswer {
    /// Mach number.
    pub mach: f64,
    /// `cycle`, `none` or `undetermined`.
    pub answer: Answer,
    /// Probability of at least one limit cycle in `(0, up_to]`.
    pub p_cycle: f64,
    /// Amplitude range of the question, deg.
    pub up_to_deg: f64,
    /// The amplitude up to which the number of cycles is decided, deg.
    pub decided_up_to_deg: f64,
    /// The cycles of the most frequent pattern (empty when no sample has one).
    pub cycles: Vec<CycleAnswer>,
    /// The answer in words.
    pub statement: String,
}

impl Question {
    /// How the range was chosen, in words: "as asked (--up-to)" or "1.5 × the largest measured α_t".
    pub fn range_source(&self) -> String {
        if self.up_to_from == "user" {
            "as asked (--up-to)".to_string()
        } else if self.about_trim {
            format!(
                "{} × the largest amplitude about the trim both sides of the data reach",
                self.factor
            )
        } else {
            format!("{} × the largest measured α_t", self.factor)
        }
    }
}

/// The amplitude range of the question, deg, and how it was chosen.
pub fn question(src: &StabilitySource, settings: &QuestionSettings) -> Question {
    let (up_to_deg, from) = match settings.up_to_deg {
        Some(u) => (u.min(UP_TO_MAX_DEG), "user"),
        None => (
            (src.amplitude_covered_deg() * DEFAULT_UP_TO_FACTOR)
                .clamp(UP_TO_MIN_DEG, UP_TO_MAX_DEG),
            "data",
        ),
    };
    Question {
        up_to_deg,
        up_to_from: from.to_string(),
        factor: DEFAULT_UP_TO_FACTOR,
        samples: settings.samples,
        seed: settings.seed,
        decided_probability: DECIDED_PROBABILITY,
        about_trim: src.about.is_some(),
    }
}

/// The sampling factor `L` (terms × rank) of the covariance, `Σ = L Lᵀ`.
pub(crate) fn sampling_factor(cov: &DMatrix<f64>) -> DMatrix<f64> {
    let n = cov.nrows();
    if n == 0 {
        return DMatrix::zeros(0, 0);
    }
    // A non-finite entry (a σ of 1e200 squared, a file edited by hand) would leave the eigen
    // iteration without convergence: such a term is not sampled (and the result says so).
    let sym = ((cov + cov.transpose()) * 0.5).map(|v| if v.is_finite() { v } else { 0.0 });
    let eig = SymmetricEigen::new(sym);
    let top = eig.eigenvalues.iter().copied().fold(0.0_f64, f64::max);
    let keep: Vec<usize> = (0..n)
        .filter(|&i| eig.eigenvalues[i] > EIGEN_FLOOR * top && top > 0.0)
        .collect();
    DMatrix::from_fn(n, keep.len(), |r, c| {
        eig.eigenvectors[(r, keep[c])] * eig.eigenvalues[keep[c]].sqrt()
    })
}

/// The standard-normal draws, `samples × rank`: sample `s` from stream `s` of the seed.
pub(crate) fn draws(seed: u64, samples: usize, rank: usize) -> Vec<Vec<f64>> {
    (0..samples)
        .map(|s| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            rng.set_stream(s as u64);
            (0..rank).map(|_| StandardNormal.sample(&mut rng)).collect()
        })
        .collect()
}

/// The zeros `(amplitude_deg, stable)` of ξ sampled on `grid_deg` (values `xi`), by sign change
/// with linear interpolation inside a step.
fn zeros(grid_deg: &[f64], xi: &[f64]) -> Vec<(f64, bool)> {
    let mut out = vec![];
    for i in 1..grid_deg.len() {
        let (a, b) = (xi[i - 1], xi[i]);
        if (a > 0.0) != (b > 0.0) {
            let t = if a == b { 0.0 } else { a / (a - b) };
            out.push((grid_deg[i - 1] + t * (grid_deg[i] - grid_deg[i - 1]), b < a));
        }
    }
    out
}

/// The `q` point (0–1) of sorted values, linear between order statistics (Hyndman & Fan type 7).
pub(crate) fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let h = (sorted.len() - 1) as f64 * q;
    let (lo, hi) = (h.floor() as usize, h.ceil() as usize);
    sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo])
}

/// The limit-cycle answer at each of `machs` (module page).
///
/// `machs` pairs each Mach number with the point estimate's limit cycles there
/// ([`super::StabilityModel::limit_cycles`], which the caller has already scanned for its own
/// table); those within the question's range are the delta-method intervals beside the samples.
pub fn answer_all(
    src: &StabilitySource,
    q: &Question,
    machs: &[(f64, Vec<LimitCycle>)],
) -> Vec<LimitCycleAnswer> {
    let m = &src.model;
    let c_hat = DVector::from_vec(m.coefficients.values());
    let l = sampling_factor(&m.coefficients.covariance);
    let z = draws(q.seed, q.samples, l.ncols());
    let steps = ((q.up_to_deg - SCAN_MIN_RAD.to_degrees()) / ANSWER_STEP_DEG)
        .ceil()
        .max(1.0) as usize;
    let lo = SCAN_MIN_RAD.to_degrees();
    let grid_deg: Vec<f64> = (0..=steps)
        .map(|i| lo + (q.up_to_deg - lo) * i as f64 / steps as f64)
        .collect();
    machs
        .iter()
        .map(|(mach, cycles)| {
            let mach = *mach;
            let rows: Vec<Vec<f64>> = grid_deg
                .iter()
                .map(|a| m.xi_weights(a.to_radians(), mach))
                .collect();
            let w = DMatrix::from_fn(grid_deg.len(), c_hat.len(), |i, j| rows[i][j]);
            // About a trim the weights are ξ's linearised sensitivity, not its terms' factors.
            let xi_hat = if m.is_about_trim() {
                DVector::from_iterator(
                    grid_deg.len(),
                    grid_deg.iter().map(|a| m.xi_value(a.to_radians(), mach)),
                )
            } else {
                &w * &c_hat
            };
            let b = &w * &l;
            let sampled: Vec<Vec<(f64, bool)>> = z
                .par_iter()
                .map(|zs| {
                    let xi: Vec<f64> = (0..grid_deg.len())
                        .map(|i| xi_hat[i] + (0..zs.len()).map(|k| b[(i, k)] * zs[k]).sum::<f64>())
                        .collect();
                    zeros(&grid_deg, &xi)
                })
                .collect();
            let nominal: Vec<LimitCycle> = cycles
                .iter()
                .copied()
                .filter(|c| c.amplitude_rad.to_degrees() <= q.up_to_deg)
                .collect();
            summarise(src, q, mach, &grid_deg, &sampled, &nominal)
        })
        .collect()
}

/// The answer at one Mach from its samples' zeros and the point estimate's cycles.
fn summarise(
    src: &StabilitySource,
    q: &Question,
    mach: f64,
    grid_deg: &[f64],
    sampled: &[Vec<(f64, bool)>],
    nominal: &[LimitCycle],
) -> LimitCycleAnswer {
    let n = sampled.len().max(1) as f64;
    let with = sampled.iter().filter(|s| !s.is_empty()).count();
    let p_cycle = with as f64 / n;
    let answer = if 1.0 - p_cycle >= DECIDED_PROBABILITY {
        Answer::None
    } else if p_cycle >= DECIDED_PROBABILITY {
        Answer::Cycle
    } else {
        Answer::Undetermined
    };
    let decided_up_to_deg = decided_up_to(grid_deg, sampled);
    // The most frequent pattern (kinds in amplitude order) among the samples with a zero; ties to
    // the pattern seen first (deterministic: samples are in seed order).
    let mut patterns: Vec<(Vec<bool>, usize)> = vec![];
    for s in sampled.iter().filter(|s| !s.is_empty()) {
        let kinds: Vec<bool> = s.iter().map(|z| z.1).collect();
        match patterns.iter_mut().find(|(p, _)| *p == kinds) {
            Some(e) => e.1 += 1,
            None => patterns.push((kinds, 1)),
        }
    }
    let best = patterns
        .iter()
        .enumerate()
        .max_by(|(i, a), (j, b)| a.1.cmp(&b.1).then(j.cmp(i)))
        .map(|(_, p)| p.clone());
    let mut cycles = vec![];
    if let Some((kinds, count)) = best {
        let nominal_matches =
            nominal.len() == kinds.len() && nominal.iter().zip(&kinds).all(|(c, k)| c.stable == *k);
        for (i, &stable) in kinds.iter().enumerate() {
            let mut v: Vec<f64> = sampled
                .iter()
                .filter(|s| s.len() == kinds.len() && s.iter().zip(&kinds).all(|(z, k)| z.1 == *k))
                .map(|s| s[i].0)
                .collect();
            v.sort_by(f64::total_cmp);
            let p50 = quantile(&v, 0.5);
            let nom = nominal_matches.then(|| &nominal[i]);
            let a = nom.map_or(p50, |c| c.amplitude_rad.to_degrees());
            let delta = nom.and_then(|c| c.sigma_rad).map(f64::to_degrees);
            cycles.push(CycleAnswer {
                amplitude_deg: a,
                stable,
                p05: quantile(&v, 0.05),
                p50,
                p95: quantile(&v, 0.95),
                probability: count as f64 / n,
                delta_p05: delta.map(|s| a - Z_90 * s),
                delta_p95: delta.map(|s| a + Z_90 * s),
                extrapolated: src.extrapolated(p50, mach),
            });
        }
    }
    let mut out = LimitCycleAnswer {
        mach,
        answer,
        p_cycle,
        up_to_deg: q.up_to_deg,
        decided_up_to_deg,
        cycles,
        statement: String::new(),
    };
    out.statement = out.words();
    out
}

/// The largest grid amplitude at which the number of zeros below it is the same in ≥
/// [`DECIDED_PROBABILITY`] of the samples (the grid's first point when none).
fn decided_up_to(grid_deg: &[f64], sampled: &[Vec<(f64, bool)>]) -> f64 {
    let n = sampled.len();
    if n == 0 {
        return grid_deg[0];
    }
    let need = (DECIDED_PROBABILITY * n as f64).ceil() as usize;
    // Count per grid point and number of zeros, from the sorted zeros of each sample.
    let kmax = sampled.iter().map(Vec::len).max().unwrap_or(0);
    let mut hist = vec![vec![0usize; kmax + 1]; grid_deg.len()];
    for s in sampled {
        let mut k = 0;
        for (i, a) in grid_deg.iter().enumerate() {
            while k < s.len() && s[k].0 <= *a {
                k += 1;
            }
            hist[i][k] += 1;
        }
    }
    (0..grid_deg.len())
        .rev()
        .find(|&i| hist[i].iter().any(|&c| c >= need))
        .map_or(grid_deg[0], |i| grid_deg[i])
}

/// A sampled probability as printed: two decimals, and "> 0.99" / "< 0.01" at the ends (a finite
/// number of samples never shows a probability of exactly 0 or 1).
pub fn format_probability(p: f64) -> String {
    if p > 0.99 {
        "> 0.99".to_string()
    } else if p < 0.01 {
        "< 0.01".to_string()
    } else {
        format!("= {p:.2}")
    }
}

impl LimitCycleAnswer {
    /// The answer in words (see the type).
    pub fn words(&self) -> String {
        let cyc = |c: &CycleAnswer| {
            format!(
                "{} limit cycle at {:.1}° (5–95 %: {:.1}–{:.1}°{})",
                if c.stable { "stable" } else { "unstable" },
                c.amplitude_deg,
                c.p05,
                c.p95,
                if c.extrapolated { ", extrapolated" } else { "" }
            )
        };
        match self.answer {
            Answer::None => format!(
                "no limit cycle below {:.1}°: P(cycle) {}",
                self.up_to_deg,
                format_probability(self.p_cycle)
            ),
            Answer::Cycle => {
                let list: Vec<String> = self.cycles.iter().map(cyc).collect();
                let mut s = format!(
                    "{}; P(cycle below {:.1}°) {}",
                    if list.is_empty() {
                        "a limit cycle".to_string()
                    } else {
                        list.join(", ")
                    },
                    self.up_to_deg,
                    format_probability(self.p_cycle)
                );
                if self.decided_up_to_deg < self.up_to_deg - ANSWER_STEP_DEG {
                    s.push_str(&format!(
                        "; their number undetermined above {:.1}°",
                        self.decided_up_to_deg
                    ));
                }
                s
            }
            Answer::Undetermined => format!(
                "undetermined above {:.1}°: P(cycle below {:.1}°) {}",
                self.decided_up_to_deg,
                self.up_to_deg,
                format_probability(self.p_cycle)
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::coefficients::{FittedCoefficients, TermValue};
    use crate::analysis::stability::{StabilityBody, StabilityModel};
    use crate::fit::config::TermKey;
    use crate::physics::Coefficient;

    /// REF-CAP-01's body and air; `C_A0 = 1.55`, `C_Nα = 0.25` held, `C_mqs = c0 + c2 α_t²` with
    /// `c0` held at 0.15 and `c2 ~ N(mu, sd²)`: ξ(A) = 2.85 + f (0.15 + c2 A²/4), f = 7.045.
    fn source(mu: f64, sd: f64, alpha_max_deg: f64) -> StabilitySource {
        let t = |c, a, v, s: Option<f64>| TermValue {
            key: TermKey::power(c, a, 0),
            value: v,
            sigma: s,
        };
        let terms = vec![
            t(Coefficient::CA, 0, 1.55, None),
            t(Coefficient::CN, 1, 0.25, None),
            t(Coefficient::Cmqs, 0, 0.15, None),
            t(Coefficient::Cmqs, 2, mu, Some(sd)),
        ];
        let mut covariance = DMatrix::zeros(4, 4);
        covariance[(3, 3)] = sd * sd;
        StabilitySource {
            name: "synthetic".into(),
            kind: super::super::source::FitKind::Shot,
            model: StabilityModel {
                coefficients: FittedCoefficients {
                    mach_ref: 2.5,
                    terms,
                    covariance,
                    tables: vec![],
                },
                body: StabilityBody {
                    mass_kg: 0.62,
                    diameter_m: 0.05,
                    iyy_kg_m2: 1.1e-4,
                },
                density_kg_m3: 1.2,
                about_rad: None,
            },
            mach_range: [2.4, 2.6],
            alpha_t_range_deg: [1.0, alpha_max_deg],
            notes: vec![],
            uncertainty: None,
            about: None,
        }
    }

    fn ask(src: &StabilitySource, up_to: Option<f64>) -> LimitCycleAnswer {
        let q = question(
            src,
            &QuestionSettings {
                up_to_deg: up_to,
                ..QuestionSettings::default()
            },
        );
        answer_all(src, &q, &[(2.5, src.model.limit_cycles(2.5))])
            .pop()
            .unwrap()
    }

    /// Standard normal CDF (Abramowitz & Stegun 7.1.26 through erf, |error| < 1.5e-7).
    fn phi(x: f64) -> f64 {
        let z = x.abs() / std::f64::consts::SQRT_2;
        let t = 1.0 / (1.0 + 0.327_591_1 * z);
        let y = 1.0
            - (((((1.061_405_429 * t - 1.453_152_027) * t) + 1.421_413_741) * t - 0.284_496_736)
                * t
                + 0.254_829_592)
                * t
                * (-z * z).exp();
        if x >= 0.0 {
            0.5 * (1.0 + y)
        } else {
            0.5 * (1.0 - y)
        }
    }

    /// With one uncertain term, ξ(A) is monotone in A and has a zero below U exactly when
    /// ξ(U) < 0: `p_cycle = Φ(−E ξ(U)/σ ξ(U))`, and the zero's 5/95 % points are those of
    /// `A* = √(−4 (2.85 + 0.15 f)/(f c2))` at c2's 5/95 % points. The sampled answer matches
    /// both within its sampling error.
    #[test]
    fn sampled_probability_and_interval_match_the_closed_form() {
        let f = 0.62 * 0.05 * 0.05 / (2.0 * 1.1e-4);
        let (mu, sd) = (-8.0, 3.0);
        let src = source(mu, sd, 12.0);
        let up = 30.0_f64;
        let a = ask(&src, Some(up));
        let u2 = up.to_radians().powi(2) / 4.0;
        let mean = 2.85 + f * (0.15 + mu * u2);
        let p = phi(-mean / (f * sd * u2));
        // Four binomial σ of 4000 samples.
        let tol = 4.0 * (p * (1.0 - p) / DEFAULT_SAMPLES as f64).sqrt() + 1e-3;
        assert!((a.p_cycle - p).abs() < tol, "p_cycle {} vs {p}", a.p_cycle);
        assert_eq!(a.answer, Answer::Undetermined, "{}", a.statement);
        // Over 90°, nearly every sample with c2 < 0 has its zero: compare the quantiles.
        let b = ask(&src, Some(90.0));
        let root = |c2: f64| (-4.0 * (2.85 + 0.15 * f) / (f * c2)).sqrt().to_degrees();
        let c = &b.cycles[0];
        assert!(c.stable);
        // The 5 % point of A* is at c2's 5 % point (most negative), conditioned on a zero below
        // 90°: c2 < c2(90°), which nearly all samples satisfy here.
        let (lo, hi) = (root(mu - Z_90 * sd), root(mu + Z_90 * sd));
        for (got, want) in [(c.p05, lo), (c.p95, hi)] {
            assert!(
                (got - want).abs() < 0.03 * want,
                "{got} vs {want} ({})",
                b.statement
            );
        }
    }

    /// A covariance with an infinite entry neither hangs nor panics.
    #[test]
    fn a_non_finite_covariance_is_survived() {
        let mut src = source(-8.0, 1.0, 12.0);
        src.model.coefficients.covariance[(3, 3)] = f64::INFINITY;
        let a = ask(&src, Some(40.0));
        assert!(a.p_cycle.is_finite());
        let r = super::super::result::analyse(&src, &Default::default());
        assert!(
            r.notes.iter().any(|n| n.contains("non-finite")),
            "{:?}",
            r.notes
        );
    }

    /// Without any σ the samples are the point estimate, and the result says so.
    #[test]
    fn no_sigma_is_said() {
        let mut src = source(-8.0, 0.0, 12.0);
        src.model.coefficients.terms[3].sigma = None;
        let r = super::super::result::analyse(&src, &Default::default());
        assert!(
            r.notes.iter().any(|n| n.contains("point estimate")),
            "{:?}",
            r.notes
        );
        assert!(
            super::super::result::analyse(&source(-8.0, 1.0, 12.0), &Default::default())
                .notes
                .is_empty()
        );
    }

    /// The same seed gives the same answer on one thread and on two; another seed differs.
    #[test]
    fn the_answer_is_the_same_whatever_the_thread_count() {
        let src = source(-8.0, 6.0, 10.0);
        let run = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| ask(&src, Some(40.0)))
        };
        assert_eq!(run(1), run(2));
        let q = QuestionSettings {
            up_to_deg: Some(40.0),
            seed: 7,
            ..QuestionSettings::default()
        };
        let other = answer_all(
            &src,
            &question(&src, &q),
            &[(2.5, src.model.limit_cycles(2.5))],
        )
        .pop()
        .unwrap();
        assert_ne!(other.p_cycle, run(1).p_cycle);
    }

    /// A well-determined term: `none` below a range short of the zero, `cycle` over one that holds
    /// it, with the delta-method interval beside the sampled one; a badly determined one:
    /// `undetermined`, with the decided amplitude below the question's.
    #[test]
    fn none_cycle_and_undetermined() {
        let sharp = source(-8.0, 0.2, 12.0);
        let none = ask(&sharp, None);
        assert_eq!(none.answer, Answer::None, "{}", none.statement);
        assert!((none.up_to_deg - 18.0).abs() < 1e-12);
        assert_eq!(none.decided_up_to_deg, none.up_to_deg);
        let cyc = ask(&sharp, Some(40.0));
        assert_eq!(cyc.answer, Answer::Cycle, "{}", cyc.statement);
        let c = &cyc.cycles[0];
        let (d05, d95) = (c.delta_p05.unwrap(), c.delta_p95.unwrap());
        assert!(((c.p95 - c.p05) / (d95 - d05) - 1.0).abs() < 0.05);
        assert!(c.extrapolated && c.stable);
        let vague = source(-8.0, 12.0, 7.0);
        let u = ask(&vague, Some(35.0));
        assert_eq!(u.answer, Answer::Undetermined, "{}", u.statement);
        assert!(u.decided_up_to_deg < u.up_to_deg);
        assert!(
            u.statement.starts_with("undetermined above"),
            "{}",
            u.statement
        );
    }
}
