//! Priors (issue 36): what the range adds to what is already known.
//!
//! - **Rank one.** On each reference shot, a prior on one term (σ_p equal to the data's σ) must
//!   give the posterior σ `√(C σ_p²/(C + σ_p²))` of the data-only variance C to 2 % (the prior at
//!   the data's estimate: the same point of linearisation), and, the prior one σ away, the
//!   posterior value the linearised combination `x_d + C/(C + σ_p²)(v − x_d)` puts it at to
//!   0.2 σ_post — for every free term. The σ with the prior one σ away is printed beside: it
//!   measures how far the model is from linear over a σ (REF-FIN-01's `Clp.a0`: 12 %).
//! - **Twin.** Low-amplitude capsule shots (α_t below ~6°, the case where the data cannot decide
//!   the nonlinear damping), a CFD-like effective-damping table drawn about the truth with its
//!   stated σ: coverage of the damping terms and of the effective damping, and the posterior σ
//!   against the rank update of the data-only covariance; and the conflict test on a prior on
//!   `Cmqs.a0` drawn about the truth (consistent) or put 5 σ_p from it.
//!
//! `RANGEFIT_PRIOR_SEEDS=n` sets the twin's seed count (default 60).

mod common;
use common::{root, terms_config_text};

use nalgebra::DMatrix;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use rangefit::fit::config::FitConfigFile;
use rangefit::fit::{fit_shot, FitConfig, FitResult, FitStatus, FlagKind};
use rangefit::input::{load_shot, Shot};
use rangefit::simulate::synth::{load_spec, resolve_facility, simulate_shot, SimulationSpec};
use rangefit::simulate::write::write_shot;
use rayon::prelude::*;
use std::path::Path;

fn config(text: &str) -> FitConfig {
    let file: FitConfigFile = toml::from_str(text).unwrap();
    FitConfig::from_file(file, Path::new("<test config>")).unwrap()
}

/// Relative tolerance of the rank-one σ (the 2 %): the posterior is linearised at its own
/// minimum, a little away from the data-only one, and its χ²_ν has one more degree of freedom.
const RANK_ONE_SIGMA_REL: f64 = 0.02;
/// Tolerance of the posterior value against the linearised combination, in σ_post.
const RANK_ONE_VALUE_SIGMAS: f64 = 0.2;

#[test]
fn one_prior_on_a_term_is_the_rank_one_update_on_the_reference_shots() {
    let mut failures = vec![];
    for (shot_file, cfg_file) in [
        ("REF-CAP-01.toml", "ref-cap-01.fit.toml"),
        ("REF-FIN-01.toml", "ref-fin-01.fit.toml"),
        ("REF-SHL-01.toml", "ref-shl-01.fit.toml"),
    ] {
        let shot = load_shot(&root().join("tests/data/reference").join(shot_file)).unwrap();
        let base_text = std::fs::read_to_string(root().join("tests/data").join(cfg_file)).unwrap();
        let data = fit_shot(&shot, &config(&base_text)).unwrap();
        assert_eq!(data.status, FitStatus::Converged, "{shot_file}");
        assert!(data.priors.is_empty() && data.prior_test.is_none());
        assert!(data.coefficients.iter().all(|c| c.sigma_data.is_none()));
        let terms: Vec<_> = data.coefficients.iter().filter(|c| !c.fixed).collect();
        let rows: Vec<String> = terms
            .par_iter()
            .map(|c| {
                let (xd, sd) = (c.value, c.sigma.unwrap());
                let sp = sd;
                let with_prior = |v: f64| {
                    let text = format!(
                        "{base_text}\n[priors]\n\"{}\" = {{ value = {v:e}, sigma = {sp:e} }}\n",
                        c.key
                    );
                    fit_shot(&shot, &config(&text)).unwrap()
                };
                let want_sigma = (sd * sd * sp * sp / (sd * sd + sp * sp)).sqrt();
                // The σ at the data's own estimate (the same linearisation point: the update's
                // algebra), the value with the prior one σ away (the solver against the
                // linearised combination), and the σ there (how far the model is from linear).
                let at = with_prior(xd);
                let v = xd + sd;
                let off = with_prior(v);
                let want_value = xd + sd * sd / (sd * sd + sp * sp) * (v - xd);
                let e_at = at.term(&c.key).unwrap();
                let e_off = off.term(&c.key).unwrap();
                let rel = e_at.sigma.unwrap() / want_sigma - 1.0;
                let dv = (e_off.value - want_value) / e_off.sigma.unwrap();
                let rel_off = e_off.sigma.unwrap() / want_sigma - 1.0;
                let mut bad = String::new();
                if at.status != FitStatus::Converged || off.status != FitStatus::Converged {
                    bad = format!(" NOT CONVERGED {} / {}", at.message, off.message);
                } else if rel.abs() > RANK_ONE_SIGMA_REL || dv.abs() > RANK_ONE_VALUE_SIGMAS {
                    bad = " FAIL".into();
                }
                format!(
                    "{shot_file} {:<8} σ_post/rank-one − 1 = {rel:+.4} (prior at x_d), {rel_off:+.4} (prior at x_d + σ)  (value − combination)/σ_post = {dv:+.3}  share {:.2}{bad}",
                    c.key,
                    at.priors[0].data_share.unwrap()
                )
            })
            .collect();
        for r in rows {
            println!("{r}");
            if r.ends_with("FAIL") || r.contains("NOT CONVERGED") {
                failures.push(r);
            }
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

/// Error message of a configuration text (written beside a prior table when given).
fn config_error(text: &str, table: Option<&str>) -> String {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("fit.toml");
    std::fs::write(&path, text).unwrap();
    if let Some(t) = table {
        std::fs::write(dir.path().join("cfd.csv"), t).unwrap();
    }
    FitConfig::load(&path).unwrap_err().to_string()
}

#[test]
fn bad_priors_are_refused_with_their_file_and_field() {
    let terms = "[terms]\nCm = [\"a1\"]\nCmqs = [\"a0\", \"a2\"]\nCA = [\"a0\"]\nCN = [\"a1\"]\n";
    let cases: Vec<(String, Option<&str>, Vec<&str>)> = vec![
        (
            format!("{terms}[priors]\n\"Cm.a3\" = {{ value = 0.1, sigma = 0.01 }}\n"),
            None,
            vec!["fit.toml", "priors.\"Cm.a3\"", "not among the model's free terms"],
        ),
        (
            format!("{terms}[fixed]\n\"Clp.a0\" = -0.01\n[priors]\n\"Clp.a0\" = {{ value = 0.1, sigma = 0.01 }}\n"),
            None,
            vec!["priors.\"Clp.a0\"", "held in [fixed]"],
        ),
        (
            format!("{terms}[priors]\n\"Cm.a1\" = {{ value = -0.1, sigma = 0.0 }}\n"),
            None,
            vec!["priors.\"Cm.a1\"", "sigma must be a finite number > 0"],
        ),
        (
            format!("{terms}[[prior]]\ncoefficient = \"Cmqs\"\nalpha_deg = 5.0\nvalue = 0.1\nsigma = -1.0\n"),
            None,
            vec!["prior[0]", "sigma must be"],
        ),
        (
            format!("{terms}[[prior]]\ncoefficient = \"Cm\"\namplitude_deg = 5.0\nvalue = 0.1\nsigma = 1.0\n"),
            None,
            vec!["prior[0]", "amplitude_deg is the effective pitch damping"],
        ),
        (
            format!("{terms}[[prior]]\ncoefficient = \"Cnp\"\nalpha_deg = 5.0\nvalue = 0.1\nsigma = 1.0\n"),
            None,
            vec!["prior[0]", "fits no term of Cnp"],
        ),
        (
            format!("{terms}[[prior_table]]\nfile = \"cfd.csv\"\ncoefficient = \"Cmqs\"\nsigma = 0.05\n"),
            Some("mach,cmqs\n2.0,0.1\n"),
            vec!["prior_table[0].file", "cfd.csv line 1", "exactly one of the columns alpha_deg"],
        ),
        (
            format!("{terms}[[prior_table]]\nfile = \"cfd.csv\"\ncoefficient = \"Cmqs\"\nsigma = 0.05\n"),
            Some("mach,amplitude_deg,cm\n2.0,5,0.1\n"),
            vec!["cfd.csv line 1", "unknown column 'cm'"],
        ),
        (
            format!("{terms}[[prior_table]]\nfile = \"cfd.csv\"\ncoefficient = \"Cmqs\"\nsigma = 0.05\n"),
            Some("mach,amplitude_deg,cmqs\n2.0,5,0.1\n2.0,abc,0.1\n"),
            vec!["cfd.csv line 3", "column 'amplitude_deg'", "expected a number"],
        ),
        (
            format!("{terms}[[prior_table]]\nfile = \"cfd.csv\"\ncoefficient = \"Cmqs\"\n"),
            Some("mach,amplitude_deg,cmqs,cmqs_sigma\n2.0,5,0.1,\n"),
            vec!["prior_table[0]", "cfd.csv line 2", "no σ"],
        ),
        (
            format!("{terms}[[prior_table]]\nfile = \"cfd.csv\"\ncoefficient = \"Cmqs\"\nsigma = 0.1\nsigma_rel = 0.1\n"),
            Some("mach,amplitude_deg,cmqs\n2.0,5,0.1\n"),
            vec!["prior_table[0]", "sigma or sigma_rel, not both"],
        ),
        (
            format!("{terms}[[prior_table]]\nfile = \"missing.csv\"\ncoefficient = \"Cmqs\"\nsigma = 0.1\n"),
            None,
            vec!["prior_table[0].file", "missing.csv"],
        ),
    ];
    for (text, table, want) in cases {
        let msg = config_error(&text, table);
        for w in &want {
            assert!(msg.contains(w), "{w:?} not in {msg:?}\n(config:\n{text})");
        }
    }
}

#[test]
fn the_forced_oscillation_table_is_a_prior_table() {
    // The comparison-table form of `--compare` (mach, amplitude_deg, cmqs, cmqs_sigma, source)
    // reads as a prior table: every row an effective-damping prior.
    let dir = tempfile::tempdir().unwrap();
    let src = root().join("ranges/forced-oscillation/deployable-capsule-45deg-cfd.csv");
    std::fs::copy(&src, dir.path().join("cfd.csv")).unwrap();
    let path = dir.path().join("fit.toml");
    std::fs::write(
        &path,
        "[terms]\nCmqs = [\"a0\", \"a2\"]\nCm = [\"a1\"]\nCA = [\"a0\"]\nCN = [\"a1\"]\n\
         [[prior_table]]\nfile = \"cfd.csv\"\ncoefficient = \"Cmqs\"\nsigma_rel = 0.2\nmach_range = [1.0, 1.5]\n",
    )
    .unwrap();
    let cfg = FitConfig::load(&path).unwrap();
    assert_eq!(cfg.priors.len(), 3, "the three amplitudes at Mach 1.2");
    let labels: Vec<String> = cfg.priors.iter().map(|p| p.label()).collect();
    assert_eq!(labels[0], "Cmqs,eff(A 2°, M 1.2)");
    assert!(cfg.priors[0].source.starts_with("cfd.csv line "));
    assert!((cfg.priors[0].sigma - 0.2 * cfg.priors[0].value.abs()).abs() < 1e-15);
}

// ---------------------------------------------------------------------------------------------
// Twin experiment.

/// The capsule of `EX-CAP-01` (C_mqs = 0.15 − 8 α_t², destabilising near 0) launched at small
/// angles: its α_t stays below ~6°, where `Cmqs.a2` is barely seen by the data.
fn low_amplitude_spec() -> SimulationSpec {
    let mut spec = load_spec(&root().join("ranges/examples/specs/EX-CAP-01.toml")).unwrap();
    spec.initial.pitch_deg = 2.0;
    spec.initial.yaw_deg = 1.0;
    spec.initial.q_rad_s = 1.0;
    spec.initial.r_rad_s = -1.5;
    spec
}

/// True `Cmqs` terms of the spec: (a0, a2).
fn true_damping(spec: &SimulationSpec) -> (f64, f64) {
    let list = &spec.aero["Cmqs"];
    let at = |k: f64| list.iter().find(|t| t[1] == k).map_or(0.0, |t| t[0]);
    (at(0.0), at(2.0))
}

/// The planar effective damping of `a0 + a2 α_t²` at amplitude A: `a0 + a2 A²/4`.
fn effective(a0: f64, a2: f64, amplitude_deg: f64) -> f64 {
    a0 + a2 * amplitude_deg.to_radians().powi(2) / 4.0
}

/// Amplitudes of the CFD-like table, deg, and its σ (of the order of a forced-oscillation
/// database's scatter between codes).
const TABLE_AMPLITUDES_DEG: [f64; 4] = [2.0, 5.0, 10.0, 15.0];
const TABLE_SIGMA: f64 = 0.03;

fn shot_of(spec: &SimulationSpec, seed: u64, dir: &Path) -> Shot {
    let mut spec = spec.clone();
    spec.seed = seed;
    spec.id = format!("PRIOR-TWIN-{seed:03}");
    let facility = resolve_facility(&spec).unwrap();
    let synthetic = simulate_shot(&spec, &facility).unwrap();
    let written = write_shot(&synthetic, &spec, &facility, dir).unwrap();
    load_shot(&written.shot).unwrap()
}

/// The posterior covariance the rank update predicts from a data-only fit for the table priors:
/// `(C_d⁻¹ + Σ a aᵀ/σ²)⁻¹`, C_d rebuilt from the result's σ's and correlation (of the CRB,
/// which the scaled one shares), over its free parameters.
fn rank_update(
    data: &FitResult,
    weights: &[Vec<(String, f64)>],
    sigma: &[f64],
) -> Vec<(String, f64)> {
    let names = &data.correlation.names;
    let n = names.len();
    let sig: Vec<f64> = names
        .iter()
        .map(|nm| {
            data.term(nm)
                .and_then(|c| c.sigma)
                .or_else(|| {
                    data.initial_state
                        .values
                        .iter()
                        .find(|v| &v.name == nm)
                        .and_then(|v| v.sigma)
                })
                .unwrap()
        })
        .collect();
    // States are in result units; the correlation is unit-free, and the prior rows touch
    // aerodynamic terms only, so the terms' block of the update is exact in any state units.
    let c = DMatrix::from_fn(n, n, |i, j| data.correlation.matrix[i][j] * sig[i] * sig[j]);
    let mut info = c.try_inverse().unwrap();
    for (w, s) in weights.iter().zip(sigma) {
        let a: Vec<f64> = names
            .iter()
            .map(|nm| w.iter().find(|(k, _)| k == nm).map_or(0.0, |x| x.1))
            .collect();
        for i in 0..n {
            for j in 0..n {
                info[(i, j)] += a[i] * a[j] / (s * s);
            }
        }
    }
    let post = info.try_inverse().unwrap();
    names
        .iter()
        .enumerate()
        .map(|(i, nm)| (nm.clone(), post[(i, i)].sqrt()))
        .collect()
}

/// What one seed gives.
struct Seed {
    /// z of Cmqs.a0, Cmqs.a2 and of each table row's effective damping, with the table prior.
    z: Vec<f64>,
    /// σ_post / rank-update σ of Cmqs.a0 and Cmqs.a2.
    ratio: Vec<f64>,
    /// σ_post / σ_data of Cmqs.a2.
    gain: f64,
    /// Conflict flagged: (consistent, 5σ off) for each σ_p/σ_data in [`CONFLICT_RATIOS`].
    flagged: Vec<(bool, bool)>,
}

/// σ_p / σ_data of the conflict test's prior on Cmqs.a0 (data shares 0.5 and 0.8).
const CONFLICT_RATIOS: [f64; 2] = [1.0, 2.0];

fn run_seed(spec: &SimulationSpec, seed: u64) -> Result<Seed, String> {
    let dir = tempfile::tempdir().unwrap();
    let shot = shot_of(spec, seed, dir.path());
    let base = terms_config_text(spec);
    let (a0, a2) = true_damping(spec);
    let data = fit_shot(&shot, &config(&base)).map_err(|e| e.to_string())?;
    if data.status != FitStatus::Converged {
        return Err(format!("seed {seed}: data-only fit {}", data.message));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(36_000 + seed);
    let mut table = String::from("amplitude_deg,cmqs\n");
    for a in TABLE_AMPLITUDES_DEG {
        let d: f64 = StandardNormal.sample(&mut rng);
        table.push_str(&format!(
            "{a},{:e}\n",
            effective(a0, a2, a) + TABLE_SIGMA * d
        ));
    }
    std::fs::write(dir.path().join("cfd.csv"), &table).unwrap();
    let text = format!(
        "{base}[[prior_table]]\nfile = \"cfd.csv\"\ncoefficient = \"Cmqs\"\nsigma = {TABLE_SIGMA}\n"
    );
    let file: FitConfigFile = toml::from_str(&text).unwrap();
    let cfg = FitConfig::from_file(file, &dir.path().join("fit.toml")).unwrap();
    let post = fit_shot(&shot, &cfg).map_err(|e| e.to_string())?;
    if post.status != FitStatus::Converged {
        return Err(format!("seed {seed}: prior fit {}", post.message));
    }
    let term_z = |key: &str, truth: f64| {
        let c = post.term(key).unwrap();
        (c.value - truth) / c.sigma.unwrap()
    };
    let mut z = vec![term_z("Cmqs.a0", a0), term_z("Cmqs.a2", a2)];
    for (q, a) in post.priors.iter().zip(TABLE_AMPLITUDES_DEG) {
        z.push((q.posterior - effective(a0, a2, a)) / q.sigma_posterior.unwrap());
    }
    let weights: Vec<Vec<(String, f64)>> = TABLE_AMPLITUDES_DEG
        .iter()
        .map(|a| {
            vec![
                ("Cmqs.a0".to_string(), 1.0),
                ("Cmqs.a2".to_string(), a.to_radians().powi(2) / 4.0),
            ]
        })
        .collect();
    let predicted = rank_update(&data, &weights, &[TABLE_SIGMA; 4]);
    let ratio: Vec<f64> = ["Cmqs.a0", "Cmqs.a2"]
        .iter()
        .map(|k| {
            let p = predicted.iter().find(|(n, _)| n == k).unwrap().1;
            post.term(k).unwrap().sigma.unwrap() / p
        })
        .collect();
    let gain =
        post.term("Cmqs.a2").unwrap().sigma.unwrap() / data.term("Cmqs.a2").unwrap().sigma.unwrap();
    let sd = data.term("Cmqs.a0").unwrap().sigma.unwrap();
    let mut flagged = vec![];
    for r in CONFLICT_RATIOS {
        let sp = r * sd;
        let d: f64 = StandardNormal.sample(&mut rng);
        let one = |v: f64| -> Result<bool, String> {
            let text =
                format!("{base}[priors]\n\"Cmqs.a0\" = {{ value = {v:e}, sigma = {sp:e} }}\n");
            let f = fit_shot(&shot, &config(&text)).map_err(|e| e.to_string())?;
            Ok(f.flags.iter().any(|fl| fl.kind == FlagKind::PriorConflict))
        };
        flagged.push((one(a0 + sp * d)?, one(a0 + 5.0 * sp)?));
    }
    Ok(Seed {
        z,
        ratio,
        gain,
        flagged,
    })
}

fn n_seeds() -> u64 {
    std::env::var("RANGEFIT_PRIOR_SEEDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(60)
}

/// Coverage bands of the issue: 68 ± 6 % and 95 ± 4 %.
const COVER1_BAND: (f64, f64) = (0.62, 0.74);
const COVER2_BAND: (f64, f64) = (0.91, 0.99);
/// The rank update's σ against the posterior's: the median within 2 % (the rank-one
/// figure), every seed within 5 % (each posterior is linearised at its own minimum).
const RANK_MEDIAN_REL: f64 = 0.02;
const RANK_SEED_REL: f64 = 0.05;

#[test]
fn a_cfd_table_decides_the_nonlinear_damping_of_low_amplitude_shots() {
    let spec = low_amplitude_spec();
    let n = n_seeds();
    let results: Vec<Result<Seed, String>> = (1..=n)
        .into_par_iter()
        .map(|k| run_seed(&spec, k))
        .collect();
    let errors: Vec<&String> = results.iter().filter_map(|r| r.as_ref().err()).collect();
    assert!(errors.is_empty(), "{errors:#?}");
    let seeds: Vec<&Seed> = results.iter().flatten().collect();
    let cover = |pick: &dyn Fn(&Seed) -> Vec<f64>, k: f64| {
        let zs: Vec<f64> = seeds.iter().flat_map(|s| pick(s)).collect();
        zs.iter().filter(|z| z.abs() <= k).count() as f64 / zs.len() as f64
    };
    let terms = |s: &Seed| s.z[..2].to_vec();
    let eff = |s: &Seed| s.z[2..].to_vec();
    let (t1, t2, e1, e2) = (
        cover(&terms, 1.0),
        cover(&terms, 2.0),
        cover(&eff, 1.0),
        cover(&eff, 2.0),
    );
    let mut ratios: Vec<f64> = seeds.iter().flat_map(|s| s.ratio.clone()).collect();
    ratios.sort_by(f64::total_cmp);
    let median_ratio = ratios[ratios.len() / 2];
    let mut gains: Vec<f64> = seeds.iter().map(|s| s.gain).collect();
    gains.sort_by(f64::total_cmp);
    let flagged = |i: usize, off: bool| {
        seeds
            .iter()
            .filter(|s| if off { s.flagged[i].1 } else { s.flagged[i].0 })
            .count() as f64
            / seeds.len() as f64
    };
    println!("prior twin, {n} seeds: coverage of Cmqs.a0, Cmqs.a2 {:.1} % / {:.1} %, of the effective damping at {TABLE_AMPLITUDES_DEG:?}° {:.1} % / {:.1} %", 100.0 * t1, 100.0 * t2, 100.0 * e1, 100.0 * e2);
    println!(
        "σ_post / rank update: median {median_ratio:.4}, range {:.4}–{:.4}; σ(Cmqs.a2) with the table / data alone: median {:.3}",
        ratios[0],
        ratios[ratios.len() - 1],
        gains[gains.len() / 2]
    );
    for (i, r) in CONFLICT_RATIOS.iter().enumerate() {
        println!(
            "conflict test, prior on Cmqs.a0 with σ_p = {r} σ_data: consistent flagged {:.1} %, 5σ_p off flagged {:.1} %",
            100.0 * flagged(i, false),
            100.0 * flagged(i, true)
        );
    }
    for (name, v, band) in [
        ("terms 1σ", t1, COVER1_BAND),
        ("terms 2σ", t2, COVER2_BAND),
        ("effective 1σ", e1, COVER1_BAND),
        ("effective 2σ", e2, COVER2_BAND),
    ] {
        assert!(
            v >= band.0 && v <= band.1,
            "{name} coverage {v:.3} outside {band:?}"
        );
    }
    assert!(
        (median_ratio - 1.0).abs() <= RANK_MEDIAN_REL,
        "median ratio {median_ratio}"
    );
    assert!(
        ratios.iter().all(|r| (r - 1.0).abs() <= RANK_SEED_REL),
        "ratios {:.4}–{:.4}",
        ratios[0],
        ratios[ratios.len() - 1]
    );
    for i in 0..CONFLICT_RATIOS.len() {
        assert!(
            flagged(i, false) <= 0.10,
            "consistent prior flagged {}",
            flagged(i, false)
        );
    }
    let last = CONFLICT_RATIOS.len() - 1;
    assert!(
        flagged(last, true) >= 0.90,
        "5σ prior flagged {}",
        flagged(last, true)
    );
}
