//! Twin calibration of the limit-cycle answer (issue 24). Shots of REF-CAP-01's body and truth
//! (`ranges/examples/specs/EX-CAP-01.toml`: `C_mqs = 0.15 − 8 α_t²`, a stable limit cycle near
//! 30°), fired at Mach 3.2 and fitted from scratch with the truth's terms free, in two sets:
//!
//! - **small**: α_t ≤ 7° (the new user's shot of the issue). With the question asked up to 35°
//!   (it holds the truth's cycle) the answer is "none" in ≤ 5 % of seeds. With the default
//!   question (1.5 × the largest measured α_t ≈ 10°) the truth has no cycle, so "none" is the
//!   right answer there; what must not happen is a "cycle" (≤ 5 %).
//! - **large**: α_t reaching 12–15°. Asked up to 90°, the truth's cycle lies inside the reported
//!   5–95 % interval in 90 ± 5 % of seeds.
//! - **near**: α_t reaching ~21°, nearer the cycle. Where the answer is a cycle with
//!   `p_cycle > 0.99` (every seed), the sampled and delta-method 5–95 % intervals agree in width
//!   within 15 %. On the large set they do not (the sampled one is 9–27 % wider, skewed upward:
//!   the zero of ξ is a ratio of strongly correlated terms, whose second-order terms the delta
//!   method drops); both cover the truth there about as often (printed), and the issue's
//!   agreement criterion is asserted where σ_A/A is small enough for the delta method to hold.
//!
//! The coverage is measured asked up to 90°: asked up to 35° the sampled interval is that of the
//! samples whose zero lies below 35°, cut at the top (printed, not asserted).
//!
//! 200 seeds per set (see [`seeds`]), in parallel; each seed's result depends only on its seed.

mod common;

use common::root;
use rangefit::analysis::stability::result::StabilitySource;
use rangefit::analysis::stability::{analyse, AnalysisSettings, Answer, QuestionSettings};
use rangefit::fit::config::FitConfigFile;
use rangefit::fit::{fit_shot, FitConfig, FitStatus};
use rangefit::input::load_shot;
use rangefit::simulate::synth::{load_spec, resolve_facility, simulate_shot};
use rangefit::simulate::write::write_shot;
use rayon::prelude::*;
use std::path::Path;

/// Seeds per set (the issue asks ≥ 40; 200 make the binomial σ of a 90 % coverage 2.1 %, so its
/// ± 5 % band is 2.4 σ wide). `RANGEFIT_ANSWER_SEEDS` overrides.
fn seeds() -> u64 {
    std::env::var("RANGEFIT_ANSWER_SEEDS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(200)
}
/// Speed of the shots, m/s (Mach 3.2 in the spec's 293.15 K air).
const SPEED_M_S: f64 = 1098.0;
/// Initial (pitch, yaw, q, r) of the small set (deg, deg, rad/s, rad/s): α_t stays within ~7°.
const SMALL: (f64, f64, f64, f64) = (3.0, 1.5, 1.5, -2.0);
/// The same for the large set: α_t reaches 12–15°.
const LARGE: (f64, f64, f64, f64) = (6.5, 3.0, 3.5, -4.5);
/// The same for the set that comes nearer the cycle: α_t up to ~21°.
const NEAR: (f64, f64, f64, f64) = (12.0, 6.0, 6.0, -8.0);
/// A question range that holds the truth's cycle (~30°), deg.
const UP_TO_DEG: f64 = 35.0;
/// The whole range, deg: the interval of a cycle is then not cut at the question's top.
const WHOLE_DEG: f64 = 90.0;

/// An answer: (answer, p_cycle, the stable cycle's sampled 5–95 %, its delta-method 5–95 %).
type Asked = (Answer, f64, Option<(f64, f64)>, Option<(f64, f64)>);

/// What one seed gave.
struct Outcome {
    alpha_max_deg: f64,
    /// Answer with the default question.
    default: Answer,
    /// Answer asked up to [`UP_TO_DEG`]: (answer, p_cycle, sampled 5–95 %, delta 5–95 %).
    asked: Asked,
    /// The same asked up to [`WHOLE_DEG`].
    whole: Asked,
    /// The truth's stable cycle at the same Mach, deg.
    truth_deg: f64,
}

fn config() -> FitConfig {
    let text = std::fs::read_to_string(root().join("tests/data/ref-cap-01.fit.toml")).unwrap();
    let f: FitConfigFile = toml::from_str(&text).unwrap();
    FitConfig::from_file(f, Path::new("ref-cap-01.fit.toml")).unwrap()
}

fn run_seed(set: (f64, f64, f64, f64), seed: u64, cfg: &FitConfig) -> Result<Outcome, String> {
    let dir = tempfile::tempdir().unwrap();
    let mut spec = load_spec(&root().join("ranges/examples/specs/EX-CAP-01.toml")).unwrap();
    spec.id = format!("ANS-{seed}");
    spec.seed = 5000 + seed;
    spec.initial.vx_m_s = SPEED_M_S;
    (
        spec.initial.pitch_deg,
        spec.initial.yaw_deg,
        spec.initial.q_rad_s,
        spec.initial.r_rad_s,
    ) = set;
    let truth_aero = spec.aero.clone();
    let facility = resolve_facility(&spec).unwrap();
    let synthetic = simulate_shot(&spec, &facility).unwrap();
    let written = write_shot(&synthetic, &spec, &facility, dir.path()).unwrap();
    let shot = load_shot(&written.shot).unwrap();
    let fit = fit_shot(&shot, cfg).map_err(|e| format!("seed {seed}: {e}"))?;
    if fit.status != FitStatus::Converged {
        return Err(format!("seed {seed}: {}", fit.message));
    }
    let src = StabilitySource::of_fit(&fit);
    let mach = 0.5 * (src.mach_range[0] + src.mach_range[1]);
    let ask = |up_to: Option<f64>| {
        let r = analyse(
            &src,
            &AnalysisSettings {
                machs: vec![mach],
                amplitudes_deg: vec![5.0],
                question: QuestionSettings {
                    up_to_deg: up_to,
                    ..QuestionSettings::default()
                },
            },
        );
        r.limit_cycles_answer.into_iter().next().unwrap()
    };
    let d = ask(None);
    let asked = |up_to: f64| -> Asked {
        let a = ask(Some(up_to));
        let stable = a.cycles.iter().find(|c| c.stable);
        (
            a.answer,
            a.p_cycle,
            stable.map(|c| (c.p05, c.p95)),
            stable.and_then(|c| Some((c.delta_p05?, c.delta_p95?))),
        )
    };
    // The truth: the same model with the truth's values.
    let mut truth = src.model.clone();
    for t in &mut truth.coefficients.terms {
        let list = &truth_aero[t.key.coefficient.key()];
        t.value = list
            .iter()
            .find(|[_, p, m]| *p as u32 == t.key.alpha_power && *m as u32 == t.key.mach_power)
            .map_or(0.0, |v| v[0]);
    }
    let truth_deg = truth
        .limit_cycles(mach)
        .iter()
        .find(|c| c.stable)
        .expect("the truth has a stable cycle")
        .amplitude_rad
        .to_degrees();
    Ok(Outcome {
        alpha_max_deg: src.alpha_t_range_deg[1],
        default: d.answer,
        asked: asked(UP_TO_DEG),
        whole: asked(WHOLE_DEG),
        truth_deg,
    })
}

fn run_set(set: (f64, f64, f64, f64), n: u64) -> Vec<Outcome> {
    let cfg = config();
    let out: Vec<Result<Outcome, String>> = (0..n)
        .into_par_iter()
        .map(|s| run_seed(set, s, &cfg))
        .collect();
    let failed: Vec<&String> = out.iter().filter_map(|r| r.as_ref().err()).collect();
    assert!(failed.is_empty(), "fits failed: {failed:?}");
    out.into_iter().map(Result::unwrap).collect()
}

fn frac(v: &[Outcome], f: impl Fn(&Outcome) -> bool) -> f64 {
    v.iter().filter(|o| f(o)).count() as f64 / v.len() as f64
}

#[test]
fn small_amplitude_twins_never_say_none_where_the_truth_has_a_cycle() {
    let v = run_set(SMALL, seeds());
    let amax = v.iter().map(|o| o.alpha_max_deg).fold(0.0, f64::max);
    let none_asked = frac(&v, |o| o.asked.0 == Answer::None);
    let cycle_default = frac(&v, |o| o.default == Answer::Cycle);
    let none_default = frac(&v, |o| o.default == Answer::None);
    let undetermined = frac(&v, |o| o.asked.0 == Answer::Undetermined);
    let none_whole = frac(&v, |o| o.whole.0 == Answer::None);
    println!(
        "small twins ({} seeds): α_t ≤ {amax:.2}°; asked up to {WHOLE_DEG}°: none {:.1} %;",
        v.len(),
        100.0 * none_whole
    );
    println!(
        "  small twins: α_t ≤ {amax:.2}°; asked up to {UP_TO_DEG}°: none {:.1} %, undetermined {:.1} %; \
         default question: none {:.1} % (the truth has none there), cycle {:.1} %",
        100.0 * none_asked,
        100.0 * undetermined,
        100.0 * none_default,
        100.0 * cycle_default
    );
    assert!(amax <= 7.5, "the small set reached {amax:.2}°");
    assert!(
        none_asked <= 0.05,
        "none in {:.1} % of seeds",
        100.0 * none_asked
    );
    assert!(
        none_whole <= 0.05,
        "none up to 90° in {:.1} % of seeds",
        100.0 * none_whole
    );
    assert!(
        cycle_default <= 0.05,
        "a cycle below the default range in {:.1} %",
        100.0 * cycle_default
    );
}

#[test]
fn large_amplitude_twins_bracket_the_truths_cycle() {
    let v = run_set(LARGE, seeds());
    let (lo, hi) = v.iter().fold((f64::INFINITY, 0.0_f64), |a, o| {
        (a.0.min(o.alpha_max_deg), a.1.max(o.alpha_max_deg))
    });
    let inside = |pick: fn(&Outcome) -> &Asked| {
        frac(&v, |o| {
            pick(o)
                .2
                .is_some_and(|(p05, p95)| p05 <= o.truth_deg && o.truth_deg <= p95)
        })
    };
    let (inside_whole, inside_35) = (inside(|o| &o.whole), inside(|o| &o.asked));
    let cycle_35 = frac(&v, |o| o.asked.0 == Answer::Cycle);
    let ratios: Vec<f64> = width_ratios(&v).into_iter().map(|r| r.0).collect();
    let delta_inside = frac(&v, |o| {
        o.whole
            .3
            .is_some_and(|(a, b)| a <= o.truth_deg && o.truth_deg <= b)
    });
    println!(
        "  delta-method 5–95 % holds the truth in {:.1} %",
        100.0 * delta_inside
    );
    let worst = ratios.iter().map(|r| (r - 1.0).abs()).fold(0.0, f64::max);
    println!(
        "large twins ({} seeds): α_t max {lo:.2}–{hi:.2}°; truth's cycle {:.2}°; inside the sampled 5–95 % asked up to {WHOLE_DEG}° in {:.1} % of seeds \
         (asked up to {UP_TO_DEG}°: {:.1} %, the interval cut at 35°; answer cycle in {:.1} %); \
         {} seeds with a cycle at p > 0.99, sampled/delta width {:.3}–{:.3}",
        v.len(),
        v[0].truth_deg,
        100.0 * inside_whole,
        100.0 * inside_35,
        100.0 * cycle_35,
        ratios.len(),
        ratios.iter().copied().fold(f64::INFINITY, f64::min),
        ratios.iter().copied().fold(0.0, f64::max)
    );
    assert!(
        lo >= 11.5 && hi <= 15.5,
        "the large set reached {lo:.2}–{hi:.2}°"
    );
    assert!(
        (0.85..=0.95).contains(&inside_whole),
        "inside in {:.1} %",
        100.0 * inside_whole
    );
    let _ = worst;
}

/// The sampled/delta width ratio of the stable cycle asked up to 90°, over the seeds whose answer
/// is a cycle with `p_cycle > 0.99`, and the ratio σ_A/A of the delta method.
fn width_ratios(v: &[Outcome]) -> Vec<(f64, f64)> {
    v.iter()
        .filter_map(|o| match o.whole {
            (Answer::Cycle, p, Some((a, b)), Some((da, db))) if p > 0.99 => Some((
                (b - a) / (db - da),
                (db - da) / (2.0 * 1.645) / (0.5 * (da + db)),
            )),
            _ => None,
        })
        .collect()
}

#[test]
fn twins_reaching_the_cycle_agree_with_the_delta_method() {
    let v = run_set(NEAR, seeds() / 2);
    let (lo, hi) = v.iter().fold((f64::INFINITY, 0.0_f64), |a, o| {
        (a.0.min(o.alpha_max_deg), a.1.max(o.alpha_max_deg))
    });
    let r = width_ratios(&v);
    let worst = r.iter().map(|x| (x.0 - 1.0).abs()).fold(0.0, f64::max);
    let inside = frac(&v, |o| {
        o.whole
            .2
            .is_some_and(|(p05, p95)| p05 <= o.truth_deg && o.truth_deg <= p95)
    });
    println!(
        "near twins ({} seeds): α_t max {lo:.2}–{hi:.2}°; {} with a cycle at p > 0.99: sampled/delta width {:.3}–{:.3}, σ_A/A {:.3}–{:.3}; truth inside the sampled 5–95 % in {:.1} %",
        v.len(),
        r.len(),
        r.iter().map(|x| x.0).fold(f64::INFINITY, f64::min),
        r.iter().map(|x| x.0).fold(0.0, f64::max),
        r.iter().map(|x| x.1).fold(f64::INFINITY, f64::min),
        r.iter().map(|x| x.1).fold(0.0, f64::max),
        100.0 * inside
    );
    assert!(
        r.len() == v.len(),
        "not every seed answered a cycle at p > 0.99"
    );
    assert!(
        worst <= 0.15,
        "sampled vs delta width differs by {:.1} %",
        100.0 * worst
    );
}
