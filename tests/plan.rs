//! Test planning (`rangefit plan`): the predicted σ's of a planned shot at REF-CAP-01's conditions
//! against the fit of REF-CAP-01 (default suite), and against the scatter of twin fits (ignored:
//! `cargo test --release --test plan -- --ignored --nocapture`; 100 seeds by default, the issue asks
//! for ≥ 40: at 40 the sampling error of a standard deviation, 11 %, is half the tolerance).

use rangefit::fit::{fit_shot, FitConfig, FitStatus};
use rangefit::input::load_shot;
use rangefit::plan::{evaluate, load_plan};
use rangefit::simulate::synth::simulate_shot;
use rangefit::simulate::write::write_shot;
use rayon::prelude::*;
use std::path::PathBuf;

/// Predicted σ within 10 % of the fit's `sigma_crb` (issue 10): the fit's CRB is the same bound
/// at the estimate instead of the truth, so the two differ by the estimate's error only.
const CRB_TOLERANCE: f64 = 0.10;
/// Predicted σ within 25 % of the scatter of ≥ 40 twin fits (issue 10; the sampling error of a
/// standard deviation over 40 seeds alone is 11 %).
const TWIN_TOLERANCE: f64 = 0.25;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn planned_sigma_matches_the_fit_crb_of_ref_cap_01() {
    let plan = load_plan(&root().join("tests/data/ref-cap-01.plan.toml")).unwrap();
    let r = evaluate(&plan, &|_| {}).unwrap();
    let shot = load_shot(&root().join("tests/data/reference/REF-CAP-01.toml")).unwrap();
    let config = FitConfig::load(&root().join("tests/data/ref-cap-01.fit.toml")).unwrap();
    let fit = fit_shot(&shot, &config).unwrap();
    assert_eq!(fit.status, FitStatus::Converged);
    assert_eq!(r.shots.len(), 1);
    for t in &r.shots[0].terms {
        let crb = fit.term(&t.key).unwrap().sigma_crb.unwrap();
        let p = t.sigma_predicted.unwrap();
        let rel = (p / crb - 1.0).abs();
        println!(
            "{:<9} predicted {p:.4e}  fit CRB {crb:.4e}  ({:+.1} %)",
            t.key,
            100.0 * (p / crb - 1.0)
        );
        assert!(rel < CRB_TOLERANCE, "{}: {p} vs {crb}", t.key);
        assert!(t.identified);
    }
    // One planned shot: the combination is that shot; the shots sweep falls as 1/√k.
    assert_eq!(r.combined.terms, r.shots[0].terms);
    let s1 = r.sweep_shots[0].sigma[0].1.unwrap();
    let s4 = r.sweep_shots[3].sigma[0].1.unwrap();
    assert!((s1 / s4 - 2.0).abs() < 1e-6, "{s1} {s4}");
    // Larger launch amplitudes identify the nonlinear damping term better.
    let cmq2 = |i: usize| {
        r.sweep_alpha0[i]
            .sigma
            .iter()
            .find(|(k, _)| k == "Cmqs.a2")
            .unwrap()
            .1
            .unwrap()
    };
    assert!(cmq2(0) > cmq2(r.sweep_alpha0.len() - 1));
}

/// A bad plan names the file and field.
#[test]
fn bad_plan_names_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(root().join("tests/data/ref-cap-01.plan.toml"))
        .unwrap()
        .replace(
            "reference/ref-arf-207m.toml",
            &root()
                .join("tests/data/reference/ref-arf-207m.toml")
                .display()
                .to_string(),
        );
    for (from, to, expect) in [
        (
            "Cmqs = [\"a0\", \"a2\"]\n[[shot]]",
            "Cmqs = [\"x2\"]\n[[shot]]",
            "terms",
        ),
        (
            "[[shot]]\n[shot.initial]",
            "[[shot]]\nalpha0_deg = 95.0\n[shot.initial]",
            "shot[1].alpha0_deg",
        ),
        ("mach_ref = 2.5", "mach_ref = \"high\"", "line 4"),
    ] {
        let path = dir.path().join("bad.plan.toml");
        assert!(text.contains(from), "{from}");
        std::fs::write(&path, text.replacen(from, to, 1)).unwrap();
        let e = load_plan(&path).unwrap_err().to_string();
        assert!(e.contains("bad.plan.toml") && e.contains(expect), "{e}");
    }
}

#[test]
#[ignore]
fn planned_sigma_matches_twin_scatter() {
    let plan = load_plan(&root().join("tests/data/ref-cap-01.plan.toml")).unwrap();
    let r = evaluate(&plan, &|_| {}).unwrap();
    let n: u64 = std::env::var("RANGEFIT_CAL_SEEDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(100);
    let mut spec = plan.template.clone();
    spec.initial = plan.shots[0].initial.unwrap();
    let config = plan.config.clone();
    let keys: Vec<String> = r.shots[0].terms.iter().map(|t| t.key.clone()).collect();
    let est: Vec<Option<Vec<f64>>> = (1..=n)
        .into_par_iter()
        .map(|k| {
            let mut s = spec.clone();
            s.seed = k;
            s.id = format!("PLAN-TWIN-{k:03}");
            let syn = simulate_shot(&s, &plan.facility).unwrap();
            let dir = tempfile::tempdir().unwrap();
            let w = write_shot(&syn, &s, &plan.facility, dir.path()).unwrap();
            let shot = load_shot(&w.shot).unwrap();
            let fit = fit_shot(&shot, &config).ok()?;
            fit.status
                .is_success()
                .then(|| keys.iter().map(|k| fit.term(k).unwrap().value).collect())
        })
        .collect();
    let ok: Vec<&Vec<f64>> = est.iter().flatten().collect();
    println!("{} of {n} twin fits converged", ok.len());
    let mut failures = vec![];
    for (j, t) in r.shots[0].terms.iter().enumerate() {
        let xs: Vec<f64> = ok.iter().map(|v| v[j]).collect();
        let m = xs.iter().sum::<f64>() / xs.len() as f64;
        let sd = (xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (xs.len() as f64 - 1.0)).sqrt();
        let p = t.sigma_predicted.unwrap();
        println!(
            "{:<9} predicted {p:.4e}  twin std {sd:.4e}  ratio {:.2}",
            t.key,
            p / sd
        );
        if (p / sd - 1.0).abs() > TWIN_TOLERANCE {
            failures.push(format!("{}: {:.2}", t.key, p / sd));
        }
    }
    assert!(failures.is_empty(), "{failures:?}");
}

/// The plan answers the limit-cycle question before firing: REF-CAP-01's shot decides it over
/// the whole range (a stable cycle near the truth's 30°); the same shot launched at a third of
/// the angles and rates (α_t within ~4°) leaves it undetermined above a lower amplitude.
#[test]
fn plan_says_up_to_where_the_limit_cycle_question_is_decided() {
    let mut plan = load_plan(&root().join("tests/data/ref-cap-01.plan.toml")).unwrap();
    let full = evaluate(&plan, &|_| {}).unwrap();
    let a = full.combined.limit_cycles.as_ref().expect("an answer");
    println!("REF-CAP-01 plan: {}", a.statement);
    assert_eq!(a.answer, rangefit::analysis::stability::Answer::Cycle);
    let c = a.cycles.iter().find(|c| c.stable).unwrap();
    assert!(c.p05 < 30.2 && 30.2 < c.p95, "{}", a.statement);
    let i = plan.shots[0].initial.as_mut().unwrap();
    i.pitch_deg /= 3.0;
    i.yaw_deg /= 3.0;
    i.q_rad_s /= 3.0;
    i.r_rad_s /= 3.0;
    plan.sweep_alpha0_deg.clear();
    let small = evaluate(&plan, &|_| {}).unwrap();
    let b = small.combined.limit_cycles.as_ref().expect("an answer");
    println!(
        "a third of the launch: α_t {:.1}–{:.1}°: {}",
        small.combined.alpha_t_range_deg[0], small.combined.alpha_t_range_deg[1], b.statement
    );
    assert_eq!(
        b.answer,
        rangefit::analysis::stability::Answer::Undetermined
    );
    assert!(b.decided_up_to_deg < c.p05, "{}", b.statement);
}
