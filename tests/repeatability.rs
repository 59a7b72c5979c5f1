//! Twin campaigns for the shot-to-shot scatter of a multiple fit (issue 19): each shot of a
//! campaign flies its OWN true aerodynamic terms, drawn from a population, and the group's
//! random-effects estimate ([`GroupFitResult::repeatability`]) must describe the population,
//! where the joint (fixed-effect) fit's σ, shrinking as 1/√n, does not.
//!
//! A campaign (seed `s`) is [`SHOTS`] shots of the Basic Finner of `EX-FIN-01` (Mach ≈ 2.4), the
//! count drawn from the seed. Each shot has its own noise seed, initial angles and speed varied
//! about the spec's by a few [`PITCH_SPREAD_DEG`] … [`SPEED_SPREAD_M_S`], and its own true
//! `Cmqs.a0` ~ N(μ, (0.10 μ)²) and `CA.a0` ~ N(μ, (0.03 μ)²), μ the spec's value ([`STUDIED`]),
//! drawn in the test with a seeded RNG and set in the spec's `aero` table before it is simulated.
//! Every true term is free (a configuration made from the spec's keys, never its values); each
//! shot is fitted alone ([`fit_shot`]), then all together ([`fit_group`], given the singles).
//! Arm "scatter" draws the per-shot values; arm "no scatter" draws the same numbers (the same
//! angles, speeds and noise) but flies every shot at μ. A campaign's outcome depends only on its
//! seed and arm; campaigns run in parallel (rayon).
//!
//! Measured per term and arm, against the population mean μ (never the campaign's sample mean):
//! the coverage of `value ± kσ_total`; the same for the joint fit's value with its statistical σ
//! (the fixed-effect coverage, which fails in the scatter arm: that is the issue); the median of
//! τ̂/τ; the coverage of a new shot's true value (drawn fresh from the population) by
//! `value ± 2σ_prediction`; in the no-scatter arm, how often τ's interval reaches 0 and
//! σ_total ≤ 1.1 σ_statistical. A campaign whose group fit fails or gives no repeatability counts
//! as a miss in every fraction.
//!
//! Acceptance (issue 19's, not loosened): the consts `SCATTER_*` and `NULL_*` below, on the
//! group's entry — except the no-scatter σ_total ≤ 1.1 σ_stat in ≥ 90 %, which no estimator of τ
//! can meet with 8–12 members ([`NULL_SIGMA_RATIO_MAX`] shows why): it is printed, and its
//! proposed replacement ([`NULL_SIGMA_MEDIAN_MAX`], [`NULL_SIGMA_Q90_MAX`]) asserted; and "the 2σ
//! prediction interval" is the 95 % one (`prediction_ci95`, [`SCATTER_PREDICT2_BAND`]). The same table is printed, not asserted, for [`estimate`] from the single fits
//! alone (`joint = None`), with a table of what the numbers rest on (the singles' normalised
//! errors about their own truths, how often τ̂ = 0, the joint fit's χ²_ν and distance from the
//! singles' combination), so that a failure says whether the joint fit or the variance component
//! is off. Every campaign fits its group in full (about 3 s for 10 shots: 80 campaigns take about
//! 2 minutes on 2 cores).
//!
//! The calibration takes a few minutes, so it is ignored by default:
//! `cargo test --release --test repeatability -- --ignored --nocapture` (campaigns per arm:
//! `RANGEFIT_REPEAT_SEEDS`, default 100). The fast test at the end runs in the default suite.

mod common;
use common::{root, terms_config_text};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use rangefit::fit::config::FitConfigFile;
use rangefit::fit::group::repeatability::estimate;
use rangefit::fit::result::group::{GroupFitResult, RepeatabilityTerm};
use rangefit::fit::{fit_group, fit_shot, FitConfig, FitResult, FitStatus, FlagKind};
use rangefit::input::{load_shot, Shot};
use rangefit::simulate::synth::{load_spec, resolve_facility, simulate_shot, SimulationSpec};
use rangefit::simulate::write::write_shot;
use rayon::prelude::*;
use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

/// Default campaigns per arm (the issue asks for ≥ 40; with 40 a coverage fraction moves in steps
/// of 2.5 % with a binomial scatter of ±7 % at 68 % and ±3.3 % at 95 %, as wide as the bands, so
/// that a right estimator fails a band one run in three; 100 halve that).
const DEFAULT_SEEDS: u64 = 100;
/// Shots per campaign, drawn uniformly from the seed (the 8–12).
const SHOTS: std::ops::RangeInclusive<usize> = 8..=12;
/// Half-width of the uniform spread of each shot's initial pitch about the spec's, deg: modest,
/// so that every shot stays in the linear regime of the finner as the spec's does.
const PITCH_SPREAD_DEG: f64 = 1.0;
/// Half-width of the spread of the initial yaw, deg.
const YAW_SPREAD_DEG: f64 = 1.0;
/// Half-width of the spread of the launch speed, m/s (±3 % of 805 m/s: Mach 2.3–2.5, inside one
/// Mach bin, so no Mach term is needed).
const SPEED_SPREAD_M_S: f64 = 25.0;

/// A term whose true value scatters between shots.
struct Studied {
    /// The coefficient's name in the spec's `aero` table.
    coefficient: &'static str,
    /// Its config key (the `a0` term, α_t⁰ (M − M_ref)⁰).
    key: &'static str,
    /// Between-shot 1σ relative to the population mean (the 10 % and 3 %).
    relative_tau: f64,
}

/// The terms studied, with the population scatter.
const STUDIED: [Studied; 2] = [
    Studied {
        coefficient: "Cmqs",
        key: "Cmqs.a0",
        relative_tau: 0.10,
    },
    Studied {
        coefficient: "CA",
        key: "CA.a0",
        relative_tau: 0.03,
    },
];

/// Scatter arm: fraction with |value − μ| ≤ σ_total, 68 ± 7 % (a Gaussian gives 68.3 %).
const SCATTER_COVER1_BAND: (f64, f64) = (0.61, 0.75);
/// Scatter arm: fraction with |value − μ| ≤ 2σ_total, 95 ± 4 % (a Gaussian gives 95.4 %).
const SCATTER_COVER2_BAND: (f64, f64) = (0.91, 0.99);
/// Scatter arm: median of τ̂/τ within ±35 % of 1 (REML is nearly unbiased in τ²; with 8–12
/// members τ̂ itself scatters by ~25 %).
const SCATTER_TAU_RATIO_BAND: (f64, f64) = (0.65, 1.35);
/// Scatter arm: fraction of new shots' true values inside the 95 % prediction interval
/// (`prediction_ci95`, value ± t_{n−2} σ_prediction), 95 ± 4 %. The issue's "2σ prediction
/// interval": ±2σ_prediction itself is printed beside it; with τ̂ from 8–12 members it covers
/// about 91 % (Higgins, Thompson & Spiegelhalter 2009, §3.2, the reason for the t quantile).
const SCATTER_PREDICT2_BAND: (f64, f64) = (0.91, 0.99);
/// Scatter arm, the premise (not its acceptance): the fixed-effect 2σ coverage falls
/// below the 2σ band, else the campaigns carry too little scatter to test anything.
const SCATTER_FIXED_COVER2_MAX: f64 = 0.91;
/// No-scatter arm: least fraction of campaigns whose τ interval reaches zero.
const NULL_TAU_ZERO_MIN: f64 = 0.90;
/// No-scatter arm, the figure (printed, not asserted): σ_total ≤ 1.1 σ_statistical in
/// ≥ 90 % of the campaigns. It asks more than n = 8–12 members can give. With equal σ's the REML
/// τ̂² is max(0, s² − σ²), s² the members' sample variance, so σ_total/σ_stat =
/// √max(1, s²/σ²) with s²/σ² ~ χ²_{n−1}/(n − 1) under no scatter: P(ratio ≤ 1.1) =
/// P(χ²_{n−1} ≤ 1.21 (n − 1)) = 0.71, 0.72, 0.73 for n = 8, 10, 12 — for any estimator unbiased
/// in τ², whatever its σ's. Measured: 0.65 for `Cmqs.a0` over 200 campaigns (docs/calibration.md
/// §5).
const NULL_SIGMA_RATIO_MAX: f64 = 1.1;
/// The fraction for [`NULL_SIGMA_RATIO_MAX`].
const NULL_SIGMA_MIN: f64 = 0.90;
/// No-scatter arm, asserted instead (the proposal): the median σ_total/σ_stat at most 1.1 (a
/// consistent group keeps its statistical σ in the typical campaign) …
const NULL_SIGMA_MEDIAN_MAX: f64 = 1.1;
/// … and its 90th percentile at most 1.35: the same law's 90th percentile, √(χ²_{n−1, 0.9}/(n − 1)),
/// is 1.31, 1.28, 1.25 for n = 8, 10, 12; 1.35 leaves room for unequal σ's and the correlated
/// terms of the multivariate model.
const NULL_SIGMA_Q90_MAX: f64 = 1.35;

/// Arm of the calibration.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Arm {
    /// Per-shot true values drawn from the population.
    Scatter,
    /// Every shot at the population mean.
    NoScatter,
}

impl Arm {
    fn name(self) -> &'static str {
        match self {
            Arm::Scatter => "scatter",
            Arm::NoScatter => "no scatter",
        }
    }

    fn tag(self) -> &'static str {
        match self {
            Arm::Scatter => "S",
            Arm::NoScatter => "N",
        }
    }
}

/// A studied term's population: mean μ (the spec's value) and between-shot τ.
#[derive(Clone, Copy)]
struct Population {
    mean: f64,
    tau: f64,
}

/// What one campaign gave for one studied term.
struct TermOutcome {
    /// The members' true values.
    truths: Vec<f64>,
    /// A new shot's true value, drawn from the population after the members.
    new_truth: f64,
    /// Per member: the single fit's (value, σ), when it gave them.
    singles: Vec<Option<(f64, f64)>>,
    /// The joint fit's (value, statistical σ).
    joint: Option<(f64, f64)>,
    /// The group's random-effects entry.
    rep: Option<RepeatabilityTerm>,
    /// The entry from the single fits alone ([`estimate`] without the joint fit): a diagnostic.
    rep_singles: Option<RepeatabilityTerm>,
}

/// Which random-effects entry a statistic is of.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Source {
    /// The group's (`GroupFitResult::repeatability`): the one the acceptance is about.
    Group,
    /// [`estimate`] from the single fits alone, `joint = None` (not asserted).
    Singles,
}

impl TermOutcome {
    fn entry(&self, source: Source) -> Option<&RepeatabilityTerm> {
        match source {
            Source::Group => self.rep.as_ref(),
            Source::Singles => self.rep_singles.as_ref(),
        }
    }
}

/// The outcome of one campaign.
struct Campaign {
    seed: u64,
    arm: Arm,
    n_shots: usize,
    /// Members the repeatability used (0 without one).
    n_used: usize,
    /// Single fits that did not converge.
    singles_failed: usize,
    /// The group's status, or the error.
    status: Result<FitStatus, String>,
    /// The joint fit's χ²_ν.
    group_chi2: f64,
    /// Whether the joint fit flagged a Mach trend (its members disagree with the shared model).
    mach_trend: bool,
    /// Per studied term.
    terms: Vec<TermOutcome>,
    /// The other shared terms (true value the same in every shot): how many have a τ interval
    /// clear of zero (a false positive), of how many.
    others_nonzero: (usize, usize),
    elapsed_s: f64,
}

fn n_seeds() -> u64 {
    std::env::var("RANGEFIT_REPEAT_SEEDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(DEFAULT_SEEDS)
}

fn base_spec() -> SimulationSpec {
    load_spec(&root().join("ranges/examples/specs/EX-FIN-01.toml")).unwrap()
}

/// The configuration freeing exactly the spec's terms (keys only, never values).
fn config_for(spec: &SimulationSpec) -> FitConfig {
    let file: FitConfigFile = toml::from_str(&terms_config_text(spec)).unwrap();
    FitConfig::from_file(file, Path::new("<repeatability config>")).unwrap()
}

/// Where a studied term's value sits in the spec's `aero` table: the entry `[v, 0, 0]`.
fn a0_value<'a>(spec: &'a mut SimulationSpec, coefficient: &str) -> &'a mut f64 {
    let list = spec.aero.get_mut(coefficient).unwrap();
    let entry = list
        .iter_mut()
        .find(|[_, a, m]| *a == 0.0 && *m == 0.0)
        .unwrap_or_else(|| panic!("{coefficient} has no a0 term in the spec"));
    &mut entry[0]
}

fn populations(base: &SimulationSpec) -> Vec<Population> {
    let mut spec = base.clone();
    STUDIED
        .iter()
        .map(|s| {
            let mean = *a0_value(&mut spec, s.coefficient);
            Population {
                mean,
                tau: s.relative_tau * mean.abs(),
            }
        })
        .collect()
}

/// One shot of a campaign to fly: its spec (noise seed, initial state, true terms).
struct PlannedShot {
    spec: SimulationSpec,
    truths: Vec<f64>,
}

/// A campaign's shots and the new shots' truths, from its seed alone. Both arms draw the same
/// numbers in the same order; the no-scatter arm then flies every shot at the mean.
fn plan(
    base: &SimulationSpec,
    pops: &[Population],
    seed: u64,
    arm: Arm,
) -> (Vec<PlannedShot>, Vec<f64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let n = rng.gen_range(SHOTS);
    let mut shots = Vec::with_capacity(n);
    for k in 0..n {
        let mut spec = base.clone();
        spec.id = format!("RPT-{}-{seed:03}-{k:02}", arm.tag());
        spec.seed = 1000 * seed + k as u64;
        spec.initial.pitch_deg += rng.gen_range(-PITCH_SPREAD_DEG..=PITCH_SPREAD_DEG);
        spec.initial.yaw_deg += rng.gen_range(-YAW_SPREAD_DEG..=YAW_SPREAD_DEG);
        spec.initial.vx_m_s += rng.gen_range(-SPEED_SPREAD_M_S..=SPEED_SPREAD_M_S);
        let mut truths = vec![];
        for (s, p) in STUDIED.iter().zip(pops) {
            let z: f64 = rng.sample(StandardNormal);
            let v = match arm {
                Arm::Scatter => p.mean + p.tau * z,
                Arm::NoScatter => p.mean,
            };
            *a0_value(&mut spec, s.coefficient) = v;
            truths.push(v);
        }
        shots.push(PlannedShot { spec, truths });
    }
    let new_truths = pops
        .iter()
        .map(|p| {
            let z: f64 = rng.sample(StandardNormal);
            match arm {
                Arm::Scatter => p.mean + p.tau * z,
                Arm::NoScatter => p.mean,
            }
        })
        .collect();
    (shots, new_truths)
}

/// Simulate the planned shots into `dir` and read them back as a range would.
fn fly(planned: &[PlannedShot], dir: &Path) -> Vec<Shot> {
    planned
        .iter()
        .map(|p| {
            let facility = resolve_facility(&p.spec).unwrap();
            let synthetic = simulate_shot(&p.spec, &facility).unwrap();
            let written = write_shot(&synthetic, &p.spec, &facility, dir).unwrap();
            load_shot(&written.shot).unwrap()
        })
        .collect()
}

/// Fit each shot alone, then the group given the singles.
fn fit_all(
    name: &str,
    shots: &[Shot],
    config: &FitConfig,
) -> (Vec<Option<FitResult>>, Result<GroupFitResult, String>) {
    let singles: Vec<Option<FitResult>> = shots.iter().map(|s| fit_shot(s, config).ok()).collect();
    let refs: Vec<&Shot> = shots.iter().collect();
    let group = fit_group(name, &refs, config, &singles).map_err(|e| e.to_string());
    (singles, group)
}

fn run_campaign(
    base: &SimulationSpec,
    pops: &[Population],
    config: &FitConfig,
    seed: u64,
    arm: Arm,
) -> Campaign {
    let t0 = Instant::now();
    let (planned, new_truths) = plan(base, pops, seed, arm);
    let dir = tempfile::tempdir().unwrap();
    let shots = fly(&planned, dir.path());
    let (singles, group) = fit_all(&format!("RPT-{}-{seed:03}", arm.tag()), &shots, config);
    let rep = group.as_ref().ok().and_then(|g| g.repeatability.as_ref());
    let converged: Vec<FitResult> = singles.iter().flatten().cloned().collect();
    let mach_ref = group.as_ref().map_or(base.mach_ref, |g| g.mach_ref);
    let from_singles = estimate(&converged, &config.free, mach_ref, None);
    let terms = STUDIED
        .iter()
        .enumerate()
        .map(|(j, s)| TermOutcome {
            truths: planned.iter().map(|p| p.truths[j]).collect(),
            new_truth: new_truths[j],
            singles: singles
                .iter()
                .map(|f| {
                    let f = f.as_ref()?;
                    let t = f.term(s.key)?;
                    Some((t.value, t.sigma?))
                })
                .collect(),
            joint: group.as_ref().ok().and_then(|g| {
                let t = g.term_estimate(s.key)?;
                Some((t.value, t.sigma?))
            }),
            rep: rep.and_then(|r| r.term(s.key)).cloned(),
            rep_singles: from_singles.as_ref().and_then(|r| r.term(s.key)).cloned(),
        })
        .collect();
    let others_nonzero = rep.map_or((0, 0), |r| {
        let others: Vec<_> = r
            .terms
            .iter()
            .filter(|t| STUDIED.iter().all(|s| s.key != t.key))
            .collect();
        (
            others.iter().filter(|t| t.tau_ci95[0] > 0.0).count(),
            others.len(),
        )
    });
    Campaign {
        seed,
        arm,
        n_shots: shots.len(),
        n_used: rep.map_or(0, |r| r.members.len()),
        singles_failed: singles
            .iter()
            .filter(|f| f.as_ref().map(|f| f.status) != Some(FitStatus::Converged))
            .count(),
        status: group.as_ref().map(|g| g.status).map_err(|e| e.clone()),
        group_chi2: group.as_ref().map_or(f64::NAN, |g| g.reduced_chi2),
        mach_trend: group
            .as_ref()
            .is_ok_and(|g| g.flags.iter().any(|f| f.kind == FlagKind::MachTrend)),
        terms,
        others_nonzero,
        elapsed_s: t0.elapsed().as_secs_f64(),
    }
}

/// The measured fractions of one term in one arm.
struct ArmStats {
    campaigns: usize,
    cover1_total: f64,
    cover2_total: f64,
    cover1_fixed: f64,
    cover2_fixed: f64,
    median_tau_ratio: f64,
    /// Median over campaigns of (sample SD of the members' truths)/τ: what τ̂ could see.
    median_sample_sd_ratio: f64,
    predict2: f64,
    /// Fraction of new shots' true values inside `prediction_ci95` (t_{n−2}).
    predict95: f64,
    tau_zero: f64,
    sigma_close: f64,
    /// Median and 90th percentile of σ_total/σ_stat.
    sigma_ratio_median: f64,
    sigma_ratio_q90: f64,
    /// Both no-scatter criteria in the same campaign.
    null_both: f64,
    /// Campaigns without a repeatability entry, or with a NaN in it.
    missing: usize,
}

fn fraction(campaigns: &[&Campaign], hit: impl Fn(&Campaign) -> bool) -> f64 {
    campaigns.iter().filter(|c| hit(c)).count() as f64 / campaigns.len().max(1) as f64
}

fn median(v: Vec<f64>) -> f64 {
    common::median(&v)
}

/// The `q` quantile of the finite values (the nearest rank).
fn quantile(mut v: Vec<f64>, q: f64) -> f64 {
    v.retain(|x| x.is_finite());
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let k = ((q * v.len() as f64).ceil() as usize).clamp(1, v.len());
    v[k - 1]
}

/// σ_total/σ_stat per campaign (a campaign without either: infinite, a miss).
fn sigma_ratios(
    campaigns: &[&Campaign],
    rep: &dyn Fn(&Campaign) -> Option<RepeatabilityTerm>,
) -> Vec<f64> {
    campaigns
        .iter()
        .map(|c| {
            rep(c)
                .and_then(|r| Some(r.sigma_total / r.sigma_statistical?))
                .unwrap_or(f64::INFINITY)
        })
        .map(|x| if x.is_nan() { f64::INFINITY } else { x })
        .collect()
}

fn sample_sd(v: &[f64]) -> f64 {
    let m = v.iter().sum::<f64>() / v.len() as f64;
    (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() as f64 - 1.0)).sqrt()
}

/// Whether every number of an entry is finite (a NaN is a miss, and reported).
fn finite(r: &RepeatabilityTerm) -> bool {
    [
        r.value,
        r.tau,
        r.tau_ci95[0],
        r.tau_ci95[1],
        r.i2,
        r.sigma_total,
        r.sigma_prediction,
    ]
    .iter()
    .all(|x| x.is_finite())
        && r.sigma_statistical.is_none_or(f64::is_finite)
}

fn arm_stats(campaigns: &[&Campaign], j: usize, pop: Population, source: Source) -> ArmStats {
    let rep = |c: &Campaign| c.terms[j].entry(source).cloned().filter(finite);
    let within_total = |k: f64| {
        fraction(campaigns, |c| {
            rep(c).is_some_and(|r| (r.value - pop.mean).abs() <= k * r.sigma_total)
        })
    };
    let within_fixed = |k: f64| {
        fraction(campaigns, |c| {
            c.terms[j]
                .joint
                .is_some_and(|(v, s)| (v - pop.mean).abs() <= k * s)
        })
    };
    let tau_zero = |c: &Campaign| rep(c).is_some_and(|r| r.tau_ci95[0] == 0.0);
    let sigma_close = |c: &Campaign| {
        rep(c).is_some_and(|r| {
            r.sigma_statistical
                .is_some_and(|s| r.sigma_total <= NULL_SIGMA_RATIO_MAX * s)
        })
    };
    ArmStats {
        campaigns: campaigns.len(),
        cover1_total: within_total(1.0),
        cover2_total: within_total(2.0),
        cover1_fixed: within_fixed(1.0),
        cover2_fixed: within_fixed(2.0),
        median_tau_ratio: median(
            campaigns
                .iter()
                .map(|c| rep(c).map_or(f64::NAN, |r| r.tau / pop.tau))
                .collect(),
        ),
        median_sample_sd_ratio: median(
            campaigns
                .iter()
                .map(|c| sample_sd(&c.terms[j].truths) / pop.tau)
                .collect(),
        ),
        predict2: fraction(campaigns, |c| {
            rep(c)
                .is_some_and(|r| (c.terms[j].new_truth - r.value).abs() <= 2.0 * r.sigma_prediction)
        }),
        predict95: fraction(campaigns, |c| {
            rep(c).is_some_and(|r| {
                let t = c.terms[j].new_truth;
                r.prediction_ci95[0] <= t && t <= r.prediction_ci95[1]
            })
        }),
        tau_zero: fraction(campaigns, tau_zero),
        sigma_close: fraction(campaigns, sigma_close),
        sigma_ratio_median: quantile(sigma_ratios(campaigns, &rep), 0.5),
        sigma_ratio_q90: quantile(sigma_ratios(campaigns, &rep), 0.9),
        null_both: fraction(campaigns, |c| tau_zero(c) && sigma_close(c)),
        missing: campaigns.iter().filter(|c| rep(c).is_none()).count(),
    }
}

fn pct(x: f64) -> String {
    format!("{:.1} %", 100.0 * x)
}

/// One line per campaign and term, for inspection: the group's entry (value, σ_total, τ̂, its
/// interval, σ_statistical, z = (value − μ)/σ_total), the joint fit (value, z with its σ, χ²_ν,
/// `T` when it flagged a Mach trend), the entry from the singles alone (value, σ_total, z), the
/// SD of the members' truths and the other shared terms whose τ interval is clear of 0.
fn campaign_lines(out: &mut String, campaigns: &[Campaign], pops: &[Population]) {
    writeln!(
        out,
        "\n{:<10} {:>4} {:>2} {:>4} {:>4} {:<9} {:<7} | {:>10} {:>9} {:>9} {:>19} {:>9} {:>7} | {:>10} {:>7} {:>6} | {:>10} {:>9} {:>6} | {:>9} {:>4} {:>5}",
        "arm", "seed", "n", "used", "fail", "group", "term", "RE value", "σ_total", "τ̂", "τ 95 %",
        "σ_stat", "z", "joint", "z", "χ²_ν", "RE singles", "σ_total", "z", "sd(true)", "oth", "t_s"
    )
    .unwrap();
    let entry = |r: Option<&RepeatabilityTerm>, mean: f64| {
        r.map_or(("-".to_string(), "-".to_string(), "-".to_string()), |r| {
            (
                format!("{:.5}", r.value),
                format!("{:.3e}", r.sigma_total),
                format!("{:+.2}", (r.value - mean) / r.sigma_total),
            )
        })
    };
    for c in campaigns {
        for (j, (s, pop)) in STUDIED.iter().zip(pops).enumerate() {
            let t = &c.terms[j];
            let status = match &c.status {
                Ok(s) => format!("{s:?}"),
                Err(_) => "error".into(),
            };
            let (joint, z_fix) = t.joint.map_or(("-".into(), "-".into()), |(v, s)| {
                (format!("{v:.5}"), format!("{:+.2}", (v - pop.mean) / s))
            });
            let (g_value, g_total, g_z) = entry(t.rep.as_ref(), pop.mean);
            let (s_value, s_total, s_z) = entry(t.rep_singles.as_ref(), pop.mean);
            let (tau, ci, stat) =
                t.rep
                    .as_ref()
                    .map_or(("-".to_string(), "-".to_string(), "-".to_string()), |r| {
                        (
                            format!("{:.3e}", r.tau),
                            format!("[{:.2e}, {:.2e}]", r.tau_ci95[0], r.tau_ci95[1]),
                            r.sigma_statistical
                                .map_or("-".into(), |s| format!("{s:.3e}")),
                        )
                    });
            writeln!(
                out,
                "{:<10} {:>4} {:>2} {:>4} {:>4} {:<9} {:<7} | {g_value:>10} {g_total:>9} {tau:>9} {ci:>19} {stat:>9} {g_z:>7} | {joint:>10} {z_fix:>7} {:>5.2}{} | {s_value:>10} {s_total:>9} {s_z:>6} | {:>9.3e} {:>2}/{} {:>5.1}",
                c.arm.name(),
                c.seed,
                c.n_shots,
                c.n_used,
                c.singles_failed,
                status,
                s.key,
                c.group_chi2,
                if c.mach_trend { "T" } else { " " },
                sample_sd(&t.truths),
                c.others_nonzero.0,
                c.others_nonzero.1,
                c.elapsed_s
            )
            .unwrap();
        }
        if let Err(e) = &c.status {
            writeln!(out, "    group fit failed: {e}").unwrap();
        }
    }
}

/// The details of the campaigns whose entry is missing or not finite (for the report).
fn odd_campaigns(out: &mut String, campaigns: &[Campaign]) {
    for c in campaigns {
        for (j, s) in STUDIED.iter().enumerate() {
            let t = &c.terms[j];
            if t.rep.as_ref().is_some_and(finite) {
                continue;
            }
            writeln!(
                out,
                "odd: {} seed {} {}: {} shots, status {:?}, entry {:?}",
                c.arm.name(),
                c.seed,
                s.key,
                c.n_shots,
                c.status,
                t.rep
            )
            .unwrap();
            for (truth, single) in t.truths.iter().zip(&t.singles) {
                writeln!(out, "    true {truth:.5}  single {single:?}").unwrap();
            }
        }
    }
}

/// The calibration table (markdown, for `docs/calibration.md`) of one source and its failed
/// criteria.
fn table(
    out: &mut String,
    campaigns: &[Campaign],
    pops: &[Population],
    source: Source,
) -> Vec<String> {
    writeln!(
        out,
        "\n| term | arm | campaigns | \\|v−μ\\| ≤ 1σ_total | ≤ 2σ_total | joint ≤ 1σ_stat | joint ≤ 2σ_stat \
         | median τ̂/τ | (median sd(true)/τ) | new shot ≤ 2σ_pred | new shot in prediction_ci95 | τ CI reaches 0 | σ_total ≤ 1.1σ_stat | both | σ_total/σ_stat median, q90 |"
    )
    .unwrap();
    writeln!(
        out,
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    )
    .unwrap();
    let mut failed = vec![];
    for (j, (s, pop)) in STUDIED.iter().zip(pops).enumerate() {
        for arm in [Arm::Scatter, Arm::NoScatter] {
            let mine: Vec<&Campaign> = campaigns.iter().filter(|c| c.arm == arm).collect();
            let st = arm_stats(&mine, j, *pop, source);
            let scatter = arm == Arm::Scatter;
            let only = |yes: bool, v: String| if yes { v } else { "—".into() };
            writeln!(
                out,
                "| `{}` | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {:.3}, {:.3} |",
                s.key,
                arm.name(),
                st.campaigns,
                pct(st.cover1_total),
                pct(st.cover2_total),
                pct(st.cover1_fixed),
                pct(st.cover2_fixed),
                only(scatter, format!("{:.2}", st.median_tau_ratio)),
                only(scatter, format!("{:.2}", st.median_sample_sd_ratio)),
                only(scatter, pct(st.predict2)),
                only(scatter, pct(st.predict95)),
                pct(st.tau_zero),
                pct(st.sigma_close),
                pct(st.null_both),
                st.sigma_ratio_median,
                st.sigma_ratio_q90,
            )
            .unwrap();
            if st.missing > 0 {
                failed.push(format!(
                    "{} {}: {} campaigns without a finite repeatability entry",
                    s.key,
                    arm.name(),
                    st.missing
                ));
            }
            let mut band = |what: &str, x: f64, (lo, hi): (f64, f64)| {
                if !(lo..=hi).contains(&x) {
                    failed.push(format!(
                        "{} {}: {what} {x:.3} outside [{lo}, {hi}]",
                        s.key,
                        arm.name()
                    ));
                }
            };
            if scatter {
                band("1σ_total coverage", st.cover1_total, SCATTER_COVER1_BAND);
                band("2σ_total coverage", st.cover2_total, SCATTER_COVER2_BAND);
                band("median τ̂/τ", st.median_tau_ratio, SCATTER_TAU_RATIO_BAND);
                band(
                    "95 % prediction-interval coverage",
                    st.predict95,
                    SCATTER_PREDICT2_BAND,
                );
                band(
                    "fixed-effect 2σ coverage (the issue's premise)",
                    st.cover2_fixed,
                    (0.0, SCATTER_FIXED_COVER2_MAX),
                );
            } else {
                band("τ CI reaching 0", st.tau_zero, (NULL_TAU_ZERO_MIN, 1.0));
                // The figure is printed above, not asserted (see NULL_SIGMA_RATIO_MAX).
                let _ = (NULL_SIGMA_RATIO_MAX, NULL_SIGMA_MIN);
                band(
                    "median σ_total/σ_stat",
                    st.sigma_ratio_median,
                    (0.0, NULL_SIGMA_MEDIAN_MAX),
                );
                band(
                    "90th percentile of σ_total/σ_stat",
                    st.sigma_ratio_q90,
                    (0.0, NULL_SIGMA_Q90_MAX),
                );
            }
        }
    }
    failed
}

/// What the table's numbers rest on, per term and arm: the single fits' normalised errors about
/// each member's own truth (their σ's right: SD 1), how often τ̂ is 0, and the σ's side by side
/// (σ_iw = (Σ 1/σ_i²)^(−½) of the singles, the information-weighted σ without correlations), how
/// far the joint fit's value is from the singles' random-effects value (in the latter's σ_total),
/// and the joint fit's χ²_ν and Mach-trend flags.
fn diagnostics(out: &mut String, campaigns: &[Campaign]) {
    writeln!(
        out,
        "\n| term | arm | singles: SD of z | \\|z\\| ≤ 2 | τ̂ = 0 | median σ_total/σ_stat | median σ_stat/σ_iw | median \\|joint − RE singles\\|/σ_total | joint χ²_ν median | Mach-trend flag |"
    )
    .unwrap();
    writeln!(out, "|---|---|---|---|---|---|---|---|---|---|").unwrap();
    for (j, s) in STUDIED.iter().enumerate() {
        for arm in [Arm::Scatter, Arm::NoScatter] {
            let mine: Vec<&Campaign> = campaigns.iter().filter(|c| c.arm == arm).collect();
            let zs: Vec<f64> = mine
                .iter()
                .flat_map(|c| {
                    let t = &c.terms[j];
                    t.truths
                        .iter()
                        .zip(&t.singles)
                        .filter_map(|(truth, f)| f.map(|(v, s)| (v - truth) / s))
                        .collect::<Vec<_>>()
                })
                .collect();
            let sd = (zs.iter().map(|z| z * z).sum::<f64>() / zs.len().max(1) as f64).sqrt();
            let within2 =
                zs.iter().filter(|z| z.abs() <= 2.0).count() as f64 / zs.len().max(1) as f64;
            let reps: Vec<(&Campaign, &RepeatabilityTerm)> = mine
                .iter()
                .filter_map(|c| Some((*c, c.terms[j].rep.as_ref()?)))
                .collect();
            let tau0 =
                reps.iter().filter(|(_, r)| r.tau == 0.0).count() as f64 / mine.len().max(1) as f64;
            let total_stat = median(
                reps.iter()
                    .map(|(_, r)| r.sigma_statistical.map_or(f64::NAN, |s| r.sigma_total / s))
                    .collect(),
            );
            let stat_iw = median(
                reps.iter()
                    .map(|(c, r)| {
                        let info: f64 = c.terms[j]
                            .singles
                            .iter()
                            .flatten()
                            .map(|(_, s)| 1.0 / (s * s))
                            .sum();
                        r.sigma_statistical.map_or(f64::NAN, |s| s * info.sqrt())
                    })
                    .collect(),
            );
            let shift = median(
                mine.iter()
                    .map(|c| {
                        let t = &c.terms[j];
                        match (t.joint, &t.rep_singles) {
                            (Some((v, _)), Some(r)) => (v - r.value).abs() / r.sigma_total,
                            _ => f64::NAN,
                        }
                    })
                    .collect(),
            );
            let chi2 = median(mine.iter().map(|c| c.group_chi2).collect());
            let trend =
                mine.iter().filter(|c| c.mach_trend).count() as f64 / mine.len().max(1) as f64;
            writeln!(
                out,
                "| `{}` | {} | {sd:.2} ({} fits) | {} | {} | {total_stat:.3} | {stat_iw:.3} | {shift:.2} | {chi2:.2} | {} |",
                s.key,
                arm.name(),
                zs.len(),
                pct(within2),
                pct(tau0),
                pct(trend),
            )
            .unwrap();
        }
    }
}

/// The calibration: both arms, [`n_seeds`] campaigns each.
#[test]
#[ignore = "long: cargo test --release --test repeatability -- --ignored --nocapture"]
fn repeatability_twin_calibration() {
    let base = base_spec();
    let pops = populations(&base);
    let config = config_for(&base);
    let n = n_seeds();
    let t0 = Instant::now();
    let jobs: Vec<(u64, Arm)> = [Arm::Scatter, Arm::NoScatter]
        .into_iter()
        .flat_map(|arm| (1..=n).map(move |s| (s, arm)))
        .collect();
    let campaigns: Vec<Campaign> = jobs
        .into_par_iter()
        .map(|(seed, arm)| run_campaign(&base, &pops, &config, seed, arm))
        .collect();
    let wall = t0.elapsed().as_secs_f64();
    let mut out = String::new();
    writeln!(
        out,
        "\n== repeatability twin: {} ({} campaigns per arm, {}–{} shots, mach_ref {}) ==",
        base.id,
        n,
        SHOTS.start(),
        SHOTS.end(),
        base.mach_ref
    )
    .unwrap();
    for (s, p) in STUDIED.iter().zip(&pops) {
        writeln!(
            out,
            "{}: μ = {}, τ = {:.5} ({} %)",
            s.key,
            p.mean,
            p.tau,
            100.0 * s.relative_tau
        )
        .unwrap();
    }
    campaign_lines(&mut out, &campaigns, &pops);
    odd_campaigns(&mut out, &campaigns);
    writeln!(out, "\nThe group's repeatability (asserted):").unwrap();
    let failed = table(&mut out, &campaigns, &pops, Source::Group);
    writeln!(
        out,
        "\nDiagnostic, not asserted: `estimate` from the single fits alone (joint = None):"
    )
    .unwrap();
    table(&mut out, &campaigns, &pops, Source::Singles);
    diagnostics(&mut out, &campaigns);
    for arm in [Arm::Scatter, Arm::NoScatter] {
        let (hit, of) = campaigns
            .iter()
            .filter(|c| c.arm == arm)
            .fold((0, 0), |a, c| {
                (a.0 + c.others_nonzero.0, a.1 + c.others_nonzero.1)
            });
        writeln!(
            out,
            "{}: the other shared terms (no true scatter) with a τ interval clear of 0: {hit}/{of}",
            arm.name()
        )
        .unwrap();
    }
    let cpu: f64 = campaigns.iter().map(|c| c.elapsed_s).sum();
    writeln!(
        out,
        "total run time {wall:.1} s wall ({cpu:.1} s summed over campaigns, {} threads)",
        rayon::current_num_threads()
    )
    .unwrap();
    for f in &failed {
        writeln!(out, "FAILED: {f}").unwrap();
    }
    print!("{out}");
    assert!(failed.is_empty(), "{}", failed.join("\n"));
}

/// Injected scatter of `Cmqs.a0` in the fast test, relative: large (2.5× the issue's), so that
/// six shots show it beyond doubt.
const FAST_RELATIVE_TAU: f64 = 0.25;
/// Its members' standard-normal deviates: the population's quantiles at (k + ½)/6 in a shuffled
/// order, so that the test does not hang on one lucky draw (their sample SD is 0.98 τ).
const FAST_Z: [f64; 6] = [0.210, -1.383, 0.674, -0.210, 1.383, -0.674];
/// |value − μ| within this many σ_total (the fast check).
const FAST_Z_MAX: f64 = 3.0;

/// Six shots with 25 % scatter of `Cmqs.a0`: the group sees it (τ > 0, its interval clear of 0)
/// and widens the σ of the mean beyond the joint fit's.
#[test]
fn repeatability_sees_large_scatter() {
    let base = base_spec();
    let config = config_for(&base);
    let mean = *a0_value(&mut base.clone(), "Cmqs");
    let planned: Vec<PlannedShot> = FAST_Z
        .iter()
        .enumerate()
        .map(|(k, z)| {
            let mut spec = base.clone();
            spec.id = format!("RPT-FAST-{k}");
            spec.seed = 700 + k as u64;
            spec.initial.pitch_deg += 0.3 * (k as f64 - 2.5);
            spec.initial.vx_m_s += 8.0 * (k as f64 - 2.5);
            let v = mean * (1.0 + FAST_RELATIVE_TAU * z);
            *a0_value(&mut spec, "Cmqs") = v;
            PlannedShot {
                spec,
                truths: vec![v],
            }
        })
        .collect();
    let dir = tempfile::tempdir().unwrap();
    let shots = fly(&planned, dir.path());
    let (singles, group) = fit_all("RPT-FAST", &shots, &config);
    for (p, f) in planned.iter().zip(&singles) {
        let t = f.as_ref().and_then(|f| f.term("Cmqs.a0"));
        println!(
            "{}: true {:.1}, single {:?}",
            p.spec.id,
            p.truths[0],
            t.map(|t| (t.value, t.sigma))
        );
    }
    let g = group.unwrap();
    let rep = g.repeatability.as_ref().expect("no repeatability");
    let r = rep.term("Cmqs.a0").expect("no Cmqs.a0 entry");
    println!("{r:?} (members {:?})", rep.members);
    let stat = r.sigma_statistical.expect("no statistical σ");
    assert_eq!(rep.members.len(), shots.len(), "{:?}", rep.members);
    assert!(r.tau > 0.0, "τ = {}", r.tau);
    assert!(r.tau_ci95[0] > 0.0, "τ interval {:?}", r.tau_ci95);
    assert!(
        r.sigma_total > stat,
        "σ_total {} ≤ σ_statistical {stat}",
        r.sigma_total
    );
    let z = (r.value - mean) / r.sigma_total;
    assert!(z.abs() <= FAST_Z_MAX, "z = {z:+.2} ({r:?})");
}
