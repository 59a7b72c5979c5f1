//! Bodies that fly about a trim far from nose-first (issue 35): a twin experiment of fragments
//! trimmed between 100° and 140°, fitted from the default start, and the same shot written in
//! both Z-Y-X branches.
//!
//! Truth per seed (drawn from the seed, never given to the fitter): the two-harmonic moment
//! `C_m = a sin α + b sin 2α` with its trim `α_eq ∈ [100°, 140°]` and slope there
//! `C_mα ∈ [−0.45, −0.25]` (`b = −C_mα/(2 sin²α_eq)`, `a = −2b cos α_eq`), `C_A = c0`,
//! `C_N = s1 sin α`, `C_mqs = c0`; the oscillation starts 5–15° from the trim, and every third
//! seed cones (a lateral rate). The fit is the default one: the start about the measured trim
//! and the full-circle default terms. Per seed the trim's `α_eq`, `C_mα` and `C_mqs` are compared
//! with the truth in units of their reported σ.
//!
//! `cargo test --release --test fragment -- --nocapture` prints the table of seeds
//! ([`DEFAULT_SEEDS`], or `RANGEFIT_TWIN_SEEDS`).

mod common;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rangefit::fit::{fit_shot, FitConfig, FitResult, FitStatus};
use rangefit::input::load_shot;
use rangefit::simulate::synth::{resolve_facility, simulate_shot, SimulationSpec};
use rangefit::simulate::write::{write_shot, Written};
use rayon::prelude::*;
use std::path::Path;

/// Seeds of the coverage run. The acceptance asks ≥ 60, but over 60 seeds the fraction within
/// 1σ has a sampling σ of √(0.68·0.32/60) = 6 %, the width of its band: a correct σ would fail
/// a band per quantity one time in three. 300 seeds make it 2.7 % (the ±6 % band 2.2 of those
/// σ's) and 1.2 % for the 2σ fraction (±4 %: 3.3σ); they take ~15 s on two cores.
const DEFAULT_SEEDS: u64 = 300;
/// Pooled fraction with |z| ≤ 1: 68 ± 6 %.
const COVER1_BAND: (f64, f64) = (0.62, 0.74);
/// Pooled fraction with |z| ≤ 2: 95 ± 4 %.
const COVER2_BAND: (f64, f64) = (0.91, 0.99);
/// χ²_ν of a fit at the global minimum: the truth's own model with Gaussian noise gives
/// χ²_ν = 1 ± √(2/ν) (ν ≈ 185: ±0.10); 1.5 is five of those σ, while a fit in a wrong basin
/// misses by orders of magnitude.
const GLOBAL_MIN_CHI2_NU: f64 = 1.5;

/// The truth of one seed.
struct Truth {
    alpha_eq_deg: f64,
    cm_alpha: f64,
    cmqs: f64,
    /// `C_A = ca` (a constant).
    ca: f64,
    /// `C_N = cn sin α`.
    cn: f64,
}

fn spec_of(seed: u64) -> (SimulationSpec, Truth) {
    let mut rng = ChaCha8Rng::seed_from_u64(0xF7A6_0000 + seed);
    let alpha_eq_deg: f64 = rng.gen_range(100.0..140.0);
    let cm_alpha: f64 = rng.gen_range(-0.45..-0.25);
    let ae = alpha_eq_deg.to_radians();
    let b = -cm_alpha / (2.0 * ae.sin().powi(2));
    let a = -2.0 * b * ae.cos();
    let ca: f64 = rng.gen_range(-0.5..-0.1);
    let cn: f64 = rng.gen_range(0.3..0.9);
    let cmqs: f64 = rng.gen_range(-8.0..-2.0);
    let amplitude: f64 = rng.gen_range(5.0..15.0) * if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
    let r_rad_s = if seed.is_multiple_of(3) {
        rng.gen_range(-4.0..4.0)
    } else {
        0.0
    };
    let text = format!(
        r#"
id = "FRAG-TWIN-{seed:03}"
facility = "spark-200m"
seed = {seed}
mach_ref = 0.6
t_max_s = 3.0

[model]
mass_kg = 2.0
diameter_m = 0.06
ixx_kg_m2 = 9.0e-4
iyy_kg_m2 = 2.1e-3
xcg_m = 0.05

[atmosphere]
pressure_pa = 101325.0
temperature_k = 293.15

[aero]
"CA.c" = [[{ca}, 0, 0]]
"CN.s" = [[{cn}, 1, 0]]
"Cm.s" = [[{a}, 1, 0], [{b}, 2, 0]]
"Cmqs.c" = [[{cmqs}, 0, 0]]

[initial]
t_s = 0.0
x_m = 0.0
y_m = 0.0
z_m = 0.0
vx_m_s = 206.0
vy_m_s = 0.0
vz_m_s = 0.0
pitch_deg = {pitch}
yaw_deg = 0.0
roll_deg = 0.0
p_rad_s = 0.0
q_rad_s = 0.0
r_rad_s = {r_rad_s}
"#,
        pitch = alpha_eq_deg + amplitude
    );
    let spec: SimulationSpec = toml::from_str(&text).expect("the twin spec parses");
    spec.validate().expect("the twin spec is valid");
    (
        spec,
        Truth {
            alpha_eq_deg,
            cm_alpha,
            cmqs,
            ca,
            cn,
        },
    )
}

/// Simulate seed `seed` into `dir` and return the shot file.
fn write_seed(seed: u64, dir: &Path) -> (Written, Truth) {
    let (spec, truth) = spec_of(seed);
    let facility = resolve_facility(&spec).unwrap();
    let synthetic = simulate_shot(&spec, &facility).unwrap();
    let written = write_shot(&synthetic, &spec, &facility, dir).unwrap();
    (written, truth)
}

/// z of α_eq, C_mα, C_mqs at the fit's stable trim (`None`: no converged fit or no stable trim).
fn z_scores(fit: &FitResult, truth: &Truth) -> Option<[f64; 3]> {
    if fit.status != FitStatus::Converged {
        return None;
    }
    let t = fit.trim.iter().filter(|t| t.stable).min_by(|a, b| {
        (a.alpha_eq_deg - truth.alpha_eq_deg)
            .abs()
            .total_cmp(&(b.alpha_eq_deg - truth.alpha_eq_deg).abs())
    })?;
    Some([
        (t.alpha_eq_deg - truth.alpha_eq_deg) / t.sigma_deg?,
        (t.cm_alpha - truth.cm_alpha) / t.cm_alpha_sigma?,
        (t.cmqs - truth.cmqs) / t.cmqs_sigma?,
    ])
}

struct Outcome {
    seed: u64,
    chi2_nu: f64,
    status: String,
    z: Option<[f64; 3]>,
}

fn run(seed: u64) -> Outcome {
    let dir = tempfile::tempdir().unwrap();
    let (written, truth) = write_seed(seed, dir.path());
    let shot = load_shot(&written.shot).unwrap();
    match fit_shot(&shot, &FitConfig::default()) {
        Ok(fit) => Outcome {
            seed,
            chi2_nu: fit.reduced_chi2,
            status: format!("{:?}", fit.status),
            z: z_scores(&fit, &truth),
        },
        Err(e) => Outcome {
            seed,
            chi2_nu: f64::NAN,
            status: e.to_string(),
            z: None,
        },
    }
}

fn print(outcomes: &[Outcome]) {
    println!("seed  status      chi2_nu   z(α_eq)  z(C_mα)  z(C_mqs)");
    for o in outcomes {
        let z = o.z.map_or("   —".to_string(), |z| {
            format!("{:+8.2} {:+8.2} {:+8.2}", z[0], z[1], z[2])
        });
        println!("{:>4}  {:<10} {:>8.3}  {z}", o.seed, o.status, o.chi2_nu);
    }
}

/// The acceptance's coverage: α_eq, C_mα and C_mqs at the trim, each, within 1σ in 68 ± 6 % and
/// 2σ in 95 ± 4 % of the seeds, every shot at the global minimum.
#[test]
fn fragment_twin_coverage() {
    let n: u64 = std::env::var("RANGEFIT_TWIN_SEEDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(DEFAULT_SEEDS);
    let outcomes: Vec<Outcome> = (1..=n).into_par_iter().map(run).collect();
    print(&outcomes);
    let mut fails = vec![];
    let missed: Vec<u64> = outcomes
        .iter()
        .filter(|o| o.chi2_nu.is_nan() || o.chi2_nu >= GLOBAL_MIN_CHI2_NU || o.z.is_none())
        .map(|o| o.seed)
        .collect();
    if !missed.is_empty() {
        fails.push(format!("not at the global minimum: seeds {missed:?}"));
    }
    let names = ["α_eq", "C_mα", "C_mqs"];
    let coverage = |z: &[f64]| {
        let f = |k: f64| z.iter().filter(|z| **z <= k).count() as f64 / z.len() as f64;
        (f(1.0), f(2.0))
    };
    let mut check = |name: &str, z: &[f64]| {
        let (c1, c2) = coverage(z);
        println!(
            "{name}: |z| ≤ 1 {:.1} %, |z| ≤ 2 {:.1} %",
            100.0 * c1,
            100.0 * c2
        );
        if !(COVER1_BAND.0..=COVER1_BAND.1).contains(&c1) {
            fails.push(format!(
                "{name}: 1σ coverage {:.1} % outside 68 ± 6 %",
                100.0 * c1
            ));
        }
        if !(COVER2_BAND.0..=COVER2_BAND.1).contains(&c2) {
            fails.push(format!(
                "{name}: 2σ coverage {:.1} % outside 95 ± 4 %",
                100.0 * c2
            ));
        }
    };
    let mut pooled = vec![];
    for (j, name) in names.iter().enumerate() {
        let z: Vec<f64> = outcomes
            .iter()
            .map(|o| o.z.map_or(f64::INFINITY, |z| z[j].abs()))
            .collect();
        check(name, &z);
        pooled.extend(z);
    }
    check("pooled", &pooled);
    assert!(fails.is_empty(), "{}", fails.join("\n"));
}

/// Seeds of the stability check: each analysis is ~0.1 s on one Mach.
const STABILITY_SEEDS: u64 = 60;
/// Over 60 seeds the fraction within 2σ has a sampling σ of √(0.95·0.05/60) = 2.8 %: 86 % is 3.2 of
/// those below 95 %, a band a correct σ leaves one time in a thousand.
const STABILITY_COVER2_MIN: f64 = 0.86;

/// `rangefit stability` on a fragment fit (issue 35): the analysis is about the stable trim the data
/// hold — the fit's own trim and σ — the trim and ξ about it within their σ of the truth's
/// (`ξ = C_D(α_eq) − C_Lα(α_eq) + (mD²/2I_y) C_mqs` with `C_D = C_A cos α + C_N sin α`,
/// `C_Lα = d(C_N cos α − C_A sin α)/dα`), and no limit cycle, the truth's damping being constant.
#[test]
fn stability_is_about_the_fitted_trim() {
    use rangefit::analysis::stability::answer::Answer;
    use rangefit::analysis::stability::result::StabilitySource;
    use rangefit::analysis::stability::{analyse, AnalysisSettings, QuestionSettings};
    let rows: Vec<Result<(f64, f64), String>> = (1..=STABILITY_SEEDS)
        .into_par_iter()
        .map(|seed| {
            let dir = tempfile::tempdir().unwrap();
            let (written, truth) = write_seed(seed, dir.path());
            let shot = load_shot(&written.shot).unwrap();
            let fit = fit_shot(&shot, &FitConfig::default()).map_err(|e| format!("{seed}: {e}"))?;
            if fit.status != FitStatus::Converged {
                return Err(format!("{seed}: {:?}", fit.status));
            }
            let src = StabilitySource::of_fit(&fit);
            let mach = src.mid_mach();
            let r = analyse(
                &src,
                &AnalysisSettings {
                    machs: vec![mach],
                    amplitudes_deg: vec![5.0],
                    question: QuestionSettings {
                        samples: 400,
                        ..QuestionSettings::default()
                    },
                },
            );
            let about = r.about.as_ref().ok_or(format!("{seed}: no `about`"))?;
            let sigma = about.sigma_deg.ok_or(format!("{seed}: no σ of the trim"))?;
            // The fit's own trim (its mean Mach differs from the middle of the range: compare
            // through the trim's Mach slope, zero here: the truth has no Mach terms).
            let t = fit
                .trim
                .iter()
                .find(|t| t.stable)
                .ok_or(format!("{seed}: no stable trim"))?;
            if (t.alpha_eq_deg - about.alpha_eq_deg).abs() > 1e-6
                || (t.sigma_deg.unwrap() / sigma - 1.0).abs() > 1e-6
            {
                return Err(format!(
                    "{seed}: about {:.6} ± {sigma:.6}° vs the fit's trim {:.6} ± {:?}",
                    about.alpha_eq_deg, t.alpha_eq_deg, t.sigma_deg
                ));
            }
            if about.from != "data" {
                return Err(format!("{seed}: about from {}", about.from));
            }
            if !r.limit_cycles.is_empty() || r.limit_cycles_answer[0].answer != Answer::None {
                return Err(format!(
                    "{seed}: a limit cycle of a constant damping: {:?} / {}",
                    r.limit_cycles, r.limit_cycles_answer[0].statement
                ));
            }
            let a = truth.alpha_eq_deg.to_radians();
            let cd = truth.ca * a.cos() + truth.cn * a.sin().powi(2);
            let cla = truth.cn * (2.0 * a).cos() - truth.ca * a.cos();
            let xi_truth = cd - cla + r.inertia_factor * truth.cmqs;
            let row = &r.table[0];
            let z_trim = (about.alpha_eq_deg - truth.alpha_eq_deg) / sigma;
            let z_xi = (row.xi - xi_truth) / row.xi_sigma.unwrap();
            println!("{seed:>3}  z(α_eq) {z_trim:+6.2}  z(ξ) {z_xi:+6.2}");
            Ok((z_trim, z_xi))
        })
        .collect();
    let errors: Vec<&String> = rows.iter().filter_map(|r| r.as_ref().err()).collect();
    assert!(errors.is_empty(), "{errors:#?}");
    let z: Vec<(f64, f64)> = rows.into_iter().map(Result::unwrap).collect();
    for (name, pick) in [("α_eq", 0), ("ξ", 1)] {
        let within = |k: f64| {
            z.iter()
                .filter(|p| if pick == 0 { p.0 } else { p.1 }.abs() <= k)
                .count() as f64
                / z.len() as f64
        };
        println!(
            "{name}: |z| ≤ 1 {:.1} %, ≤ 2 {:.1} %",
            100.0 * within(1.0),
            100.0 * within(2.0)
        );
        assert!(
            within(2.0) >= STABILITY_COVER2_MIN,
            "{name}: {:.1} % within 2σ",
            100.0 * within(2.0)
        );
    }
}

/// Rewrite a shot table: rows `i % 2 == 1` in the other Z-Y-X branch (pitch 180° − θ, yaw
/// ψ + 180°), and every third row's yaw turned by a whole turn (wrapping through ±180°).
fn other_branch(csv: &str) -> String {
    let mut lines = csv.lines();
    let header = lines.next().unwrap();
    let cols: Vec<&str> = header.split(',').collect();
    let ip = cols.iter().position(|c| *c == "pitch_deg").unwrap();
    let iy = cols.iter().position(|c| *c == "yaw_deg").unwrap();
    let mut out = format!("{header}\n");
    for (i, line) in lines.enumerate() {
        let mut cells: Vec<String> = line.split(',').map(str::to_string).collect();
        let (p, y): (f64, f64) = (cells[ip].parse().unwrap(), cells[iy].parse().unwrap());
        let (mut p2, mut y2) = (p, y);
        if i % 2 == 1 {
            p2 = if p >= 0.0 { 180.0 - p } else { -180.0 - p };
            y2 = y + 180.0;
        }
        if i % 3 == 0 {
            y2 -= 360.0;
        }
        cells[ip] = format!("{p2}");
        cells[iy] = format!("{y2}");
        out.push_str(&cells.join(","));
        out.push('\n');
    }
    out
}

/// The same shot written in both branches (and with yaw wrapping) fits to the same χ² (1e-9
/// relative: the rows are read into the principal branch, equal to rounding) and coefficients.
#[test]
fn both_branches_give_the_same_fit() {
    let dir = tempfile::tempdir().unwrap();
    let (written, _) = write_seed(3, dir.path());
    let path = written.shot;
    let a = fit_shot(&load_shot(&path).unwrap(), &FitConfig::default()).unwrap();
    let csv_path = written.table;
    let csv = std::fs::read_to_string(&csv_path).unwrap();
    let rewritten = other_branch(&csv);
    assert_ne!(csv, rewritten);
    std::fs::write(&csv_path, rewritten).unwrap();
    let shot = load_shot(&path).unwrap();
    assert!(shot.observations.iter().any(|o| o.alternate_branch));
    let b = fit_shot(&shot, &FitConfig::default()).unwrap();
    let rel = (a.chi2 - b.chi2).abs() / a.chi2;
    assert!(rel < 1e-9, "χ² {} vs {} (relative {rel:e})", a.chi2, b.chi2);
    for (ca, cb) in a.coefficients.iter().zip(&b.coefficients) {
        assert_eq!(ca.key, cb.key);
        let tol = 1e-6 * ca.sigma.unwrap_or(ca.value.abs().max(1e-12));
        assert!(
            (ca.value - cb.value).abs() <= tol,
            "{}: {} vs {}",
            ca.key,
            ca.value,
            cb.value
        );
    }
}

/// A harmonic of the wrong kind is refused with the file, the field and why.
#[test]
fn harmonic_of_the_wrong_kind_is_refused_with_its_field() {
    let parse = |text: &str| {
        let file: rangefit::fit::config::FitConfigFile = toml::from_str(text).unwrap();
        FitConfig::from_file(file, Path::new("frag.fit.toml"))
            .err()
            .map(|e| e.to_string())
    };
    let cases = [
        ("[terms]\nCm = [\"c1\"]\n", "frag.fit.toml: terms.Cm: 'c1':"),
        ("[terms]\nCA = [\"s1\"]\n", "frag.fit.toml: terms.CA: 's1':"),
        (
            "[terms]\nCm = [\"s10\"]\n",
            "frag.fit.toml: terms.Cm: 's10'",
        ),
        (
            "[terms]\nCm = [\"s1\"]\n[fixed]\n\"Cmqs.s1\" = 1.0\n",
            "frag.fit.toml: fixed.\"Cmqs.s1\"",
        ),
    ];
    for (text, want) in cases {
        let msg = parse(text).unwrap_or_else(|| panic!("{text:?} was accepted"));
        assert!(msg.starts_with(want), "{text:?}: {msg}");
    }
    assert!(parse("[terms]\nCm = [\"s1\", \"s2\"]\nCA = [\"c0\"]\n").is_none());
}

/// A fragment whose axial force varies with α_t (`CA.c1` in the truth) fitted with the default
/// terms (constant C_A) converges far above the noise: the status is `misfit` (not a result, exit
/// 1), and the flag names the model, not the start, as the likely cause.
#[test]
fn a_model_short_of_terms_is_a_misfit_that_names_the_model() {
    let (mut spec, _) = spec_of(1);
    spec.aero.get_mut("CA.c").unwrap().push([1.0, 1.0, 0.0]);
    let dir = tempfile::tempdir().unwrap();
    let facility = resolve_facility(&spec).unwrap();
    let synthetic = simulate_shot(&spec, &facility).unwrap();
    let written = write_shot(&synthetic, &spec, &facility, dir.path()).unwrap();
    let fit = fit_shot(&load_shot(&written.shot).unwrap(), &FitConfig::default()).unwrap();
    assert!(fit.reduced_chi2 > 3.0, "χ²_ν {}", fit.reduced_chi2);
    assert_eq!(fit.status, FitStatus::Misfit, "{}", fit.message);
    assert!(!fit.status.is_success());
    assert!(
        fit.message.contains("the model is the likely cause"),
        "{}",
        fit.message
    );
}

/// Each coefficient's z against its truth in the bundled fragment campaign must stay within this:
/// a correct σ leaves it with p = 6e-5 per number (18 numbers: 1e-3 for the campaign).
const CAMPAIGN_Z_MAX: f64 = 4.0;

/// The bundled fragment campaign (`ranges/fragment/campaign`): every shot and the group converge,
/// each fit's trim, `C_mα` and `C_mqs` at its mean Mach lie within [`CAMPAIGN_Z_MAX`] σ of the
/// truth's (`C_m = (0.22 + 0.15 (M − 0.6)) sin α + 0.22 sin 2α`, `C_mqs = −5`), and the group's
/// trim curve follows the truth's over its Mach span.
#[test]
fn fragment_campaign_trims_follow_the_truth_in_mach() {
    use rangefit::campaign::database::{sources, trims, trims_csv, SourceKind};
    use rangefit::campaign::{run_campaign, Campaign, RunOptions, Silent};
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let c = Campaign::load(&root.join("ranges/fragment/campaign/fragment.campaign.toml")).unwrap();
    let run = run_campaign(&c, RunOptions { jobs: 2 }, &Silent).unwrap();
    assert!(run.all_succeeded(), "{:?}", run.failures());
    let truth = |m: f64| {
        let (a, b) = (0.22 + 0.15 * (m - 0.6), 0.22);
        let eq = (-a / (2.0 * b)).acos();
        (eq, a * eq.cos() + 2.0 * b * (2.0 * eq).cos())
    };
    let src = sources(&run);
    let rows = trims(&src);
    assert_eq!(rows.len(), 6, "one trim per shot and one for the group");
    let mut worst = 0.0_f64;
    for r in &rows {
        let (eq, slope) = truth(r.mach);
        let z = [
            (r.at.alpha_eq.value - eq) / r.at.alpha_eq.sigma.unwrap(),
            (r.at.cm_alpha.value - slope) / r.at.cm_alpha.sigma.unwrap(),
            (r.at.cmqs.value + 5.0) / r.at.cmqs.sigma.unwrap(),
        ];
        println!(
            "{:<4} M {:.3}: z {:+.2} {:+.2} {:+.2}",
            r.name, r.mach, z[0], z[1], z[2]
        );
        worst = z.iter().fold(worst, |w, z| w.max(z.abs()));
        if r.kind == SourceKind::Group {
            assert!(
                r.curve.len() >= 15,
                "the group's curve: {} points",
                r.curve.len()
            );
            for (m, q) in &r.curve {
                let zc = (q.alpha_eq.value - truth(*m).0) / q.alpha_eq.sigma.unwrap();
                assert!(zc.abs() < CAMPAIGN_Z_MAX, "group curve at M {m}: z {zc}");
            }
        }
    }
    assert!(worst < CAMPAIGN_Z_MAX, "largest |z| {worst}");
    let csv = trims_csv(&src).unwrap();
    assert_eq!(csv.lines().count(), 7);
    assert!(csv.starts_with("source,source_kind,mach,alpha_eq_deg,sigma_deg,"));
}

/// The plan's predicted σ of a trim and of C_mα, C_mqs there (`ranges/fragment/plan/FRAG-01.plan.toml`,
/// FRAG-01's body, truth and launch) is the fit's σ of the simulated shot (`ranges/fragment/FRAG-01`)
/// without its χ²_ν scaling: both are the Cramér–Rao bound, at the truth and at the fitted values.
/// The two points differ by the fit's error (~1σ of each term), which moves the bound by ~1e-3 of
/// itself; 2 % is that with room.
const PLAN_FIT_SIGMA_RATIO_TOL: f64 = 0.02;

#[test]
fn plan_predicts_the_trims_sigma_the_fit_reports() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let plan =
        rangefit::plan::load_plan(&root.join("ranges/fragment/plan/FRAG-01.plan.toml")).unwrap();
    let r = rangefit::plan::evaluate(&plan, &|_| {}).unwrap();
    let shot = load_shot(&root.join("ranges/fragment/FRAG-01.toml")).unwrap();
    let fit = fit_shot(&shot, &FitConfig::default()).unwrap();
    assert_eq!(fit.status, FitStatus::Converged);
    let t = fit.trim.iter().find(|t| t.stable).unwrap();
    let p = &r.shots[0].trims;
    assert_eq!(p.len(), 1, "one planned trim: {p:?}");
    let p = &p[0];
    assert!(
        (p.alpha_eq_deg - 120.0).abs() < 1e-9,
        "the expected trim {}",
        p.alpha_eq_deg
    );
    let scale = fit.reduced_chi2.sqrt();
    for (name, planned, fitted) in [
        ("α_eq", p.sigma_deg, t.sigma_deg),
        ("C_mα", p.cm_alpha_sigma, t.cm_alpha_sigma),
        ("C_mqs", p.cmqs_sigma, t.cmqs_sigma),
    ] {
        let ratio = planned.unwrap() * scale / fitted.unwrap();
        println!("{name}: planned {planned:?}, fitted {fitted:?}, ratio ×√χ²_ν {ratio:.4}");
        assert!(
            (ratio - 1.0).abs() < PLAN_FIT_SIGMA_RATIO_TOL,
            "{name}: ratio {ratio}"
        );
    }
    // Two shots: σ/√2.
    let c = &r.combined.trims[0];
    let two = c.sigma_deg.unwrap() / p.sigma_deg.unwrap();
    assert!((two - 0.5f64.sqrt()).abs() < 1e-3, "two shots: ratio {two}");
}

/// Model selection offers harmonic candidates like power ones (issue 35): on FRAG-01 (truth
/// `CA.c0, CN.s1, Cm.s1, Cm.s2, Cmqs.c0`) BIC keeps the truth's terms against five spurious
/// harmonics; a harmonic of the wrong kind is refused with its field; and a selection from
/// `[terms]` that cannot follow the motion (no C_N: the fit does not converge) says so.
#[test]
fn selection_offers_harmonics() {
    use rangefit::fit::result::FlagKind;
    use rangefit::fit::studies::select::{load_config, select_and_fit};
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let shot = load_shot(&root.join("ranges/fragment/FRAG-01.toml")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, text: &str| {
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let good = write(
        "good.fit.toml",
        "[terms]\nCA = [\"c0\"]\nCN = [\"s1\"]\nCm = [\"s1\", \"s2\"]\nCmqs = [\"c0\"]\n[select]\ncandidates = { Cm = [\"s3\"], Cmqs = [\"c1\", \"c2\"], CA = [\"c2\"], CN = [\"s2\"] }\n",
    );
    let (config, settings) = load_config(&good).unwrap();
    let fit = select_and_fit(&shot, &config, &settings.unwrap()).unwrap();
    assert_eq!(fit.status, FitStatus::Converged);
    let chosen = &fit.selection.as_ref().unwrap().chosen;
    assert_eq!(
        chosen,
        &["CA.c0", "CN.s1", "Cm.s1", "Cm.s2", "Cmqs.c0"],
        "{chosen:?}"
    );
    let wrong = write(
        "wrong.fit.toml",
        "[terms]\nCm = [\"s1\", \"s2\"]\n[select]\ncandidates = { Cm = [\"c2\"] }\n",
    );
    let e = load_config(&wrong).unwrap_err().to_string();
    assert!(
        e.contains("select.candidates.Cm: 'c2'") && e.contains("sine"),
        "{e}"
    );
    let short = write(
        "short.fit.toml",
        "[terms]\nCA = [\"c0\"]\nCm = [\"s1\", \"s2\"]\nCmqs = [\"c0\"]\n[select]\ncandidates = { CN = [\"s1\"] }\n",
    );
    let (config, settings) = load_config(&short).unwrap();
    let fit = select_and_fit(&shot, &config, &settings.unwrap()).unwrap();
    assert!(
        fit.flags.iter().any(|f| f.kind == FlagKind::NotConverged
            && f.message
                .contains("model selection started from [terms] whose fit did not converge")),
        "{:?}",
        fit.flags
    );
}
