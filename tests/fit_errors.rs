//! Fits that cannot be set up (`Err`, naming the cause), fits that run but fail (a status, never a
//! panic), outliers flagged and rejected, configuration errors naming the file and field, and
//! bounds and linear constraints honoured.
//!
//! Every shot is simulated into a temporary folder from a linear capsule spec whose terms are the
//! default fit model (`CA.a0, CN.a1, Cm.a1, Cmqs.a0`), so the default configuration is the true
//! model and departures from truth come from noise, outliers, bounds or constraints alone.

mod common;
use common::root as manifest;

use rangefit::fit::{fit_shot, FitConfig, FitError, FitResult, FitStatus, FlagKind};
use rangefit::input::{load_shot, Channel, Shot};
use rangefit::simulate::synth::{load_spec, resolve_facility, simulate_shot};
use rangefit::simulate::write::write_shot;
use std::path::{Path, PathBuf};

/// True values of the linear capsule (the spec's `[aero]`).
const TRUTH: [(&str, f64); 4] = [
    ("CA.a0", 1.55),
    ("CN.a1", 0.25),
    ("Cm.a1", -0.12),
    ("Cmqs.a0", -0.2),
];

/// Relative closeness of an estimate to a bound that counts as "on it": the solver's bounded QP
/// lands on an active bound to rounding, and the library itself flags `at_bound` within 1e-7.
const ON_BOUND_REL: f64 = 1e-6;

/// Slack allowed on an active linear constraint: the QP step satisfies it to solver precision
/// (~1e-9 on O(1) coefficients); 1e-7 leaves room without admitting a real violation.
const CONSTRAINT_SLACK: f64 = 1e-7;

/// The linear capsule in the project's 207 m range, plus `extra` TOML (arrays of tables, or
/// top-level keys placed before the first table).
fn spec_text(top: &str, extra: &str) -> String {
    let facility = manifest().join("ranges/arf-207m.toml");
    format!(
        r#"
id = "LIN-CAP"
facility = "{facility}"
seed = 7
mach_ref = 2.5
t_max_s = 3.0
{top}

[model]
mass_kg = 0.62
diameter_m = 0.05
ixx_kg_m2 = 1.6e-4
iyy_kg_m2 = 1.1e-4

[atmosphere]
pressure_pa = 101325.0
temperature_k = 293.15

[aero]
CA = [[1.55, 0, 0]]
CN = [[0.25, 1, 0]]
Cm = [[-0.12, 1, 0]]
Cmqs = [[-0.2, 0, 0]]

[initial]
t_s = 0.0
x_m = 0.0
y_m = 0.01
z_m = -0.02
vx_m_s = 960.0
vy_m_s = 0.3
vz_m_s = -1.0
pitch_deg = 6.0
yaw_deg = 3.0
roll_deg = 0.0
p_rad_s = 0.0
q_rad_s = 3.0
r_rad_s = -4.0
{extra}
"#,
        facility = facility.display()
    )
}

/// Simulate the spec into `dir` and return the written shot file.
fn simulate_into(dir: &Path, top: &str, extra: &str) -> PathBuf {
    let spec_path = dir.join("spec.toml");
    std::fs::write(&spec_path, spec_text(top, extra)).unwrap();
    let spec = load_spec(&spec_path).unwrap();
    let facility = resolve_facility(&spec).unwrap();
    let shot = simulate_shot(&spec, &facility).unwrap();
    write_shot(&shot, &spec, &facility, dir).unwrap().shot
}

fn simulated(dir: &Path, top: &str, extra: &str) -> Shot {
    load_shot(&simulate_into(dir, top, extra)).unwrap()
}

fn write_config(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn value(fit: &FitResult, key: &str) -> f64 {
    fit.term(key)
        .unwrap_or_else(|| panic!("{key} not in the fit"))
        .value
}

/// Σ ((estimate − truth)/σ)² over the true terms, with the σ's of `sigmas`.
fn distance_to_truth(fit: &FitResult, sigmas: &FitResult) -> f64 {
    TRUTH
        .iter()
        .map(|(k, v)| {
            let s = sigmas.term(k).unwrap().sigma.expect("free term has a σ");
            ((value(fit, k) - v) / s).powi(2)
        })
        .sum()
}

// ---------------------------------------------------------------------------------------------
// Fits that cannot be set up.

#[test]
fn too_few_stations_for_the_terms() {
    let dir = tempfile::tempdir().unwrap();
    // Six stations, eight free terms (the reference capsule's nonlinear model).
    let shot = simulated(
        dir.path(),
        r#"stations = ["S01", "S02", "S03", "S04", "S05", "S06"]"#,
        "",
    );
    assert_eq!(shot.observations.len(), 6);
    let config = FitConfig::load(&manifest().join("tests/data/ref-cap-01.fit.toml")).unwrap();
    assert_eq!(config.free.len(), 8);
    let err = fit_shot(&shot, &config).expect_err("6 stations cannot separate 8 terms");
    assert!(
        matches!(
            err,
            FitError::TooFewStations { .. } | FitError::TooFewMeasurements { .. }
        ),
        "unexpected error: {err:?}"
    );
    let msg = err.to_string();
    assert!(msg.contains("LIN-CAP.toml"), "names the shot file: {msg}");
    assert!(msg.contains("too few"), "names the cause: {msg}");
    assert!(msg.contains("8 free aerodynamic terms"), "{msg}");
    if let FitError::TooFewStations {
        stations,
        terms,
        need,
        ..
    } = err
    {
        assert_eq!((stations, terms), (6, 8));
        assert!(need > 6);
    }
}

/// Blank every cell of `column` in the shot's table (the shot file and facility stay).
fn blank_column(shot_path: &Path, column: &str) {
    let table = shot_path.with_extension("csv");
    let text = std::fs::read_to_string(&table).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let k = header.iter().position(|h| *h == column).unwrap();
    let mut out = header.join(",") + "\n";
    for line in lines {
        let mut cells: Vec<&str> = line.split(',').collect();
        cells[k] = "";
        out.push_str(&cells.join(","));
        out.push('\n');
    }
    std::fs::write(&table, out).unwrap();
}

fn missing_channel_error(column: &str) -> String {
    let dir = tempfile::tempdir().unwrap();
    let path = simulate_into(dir.path(), "", "");
    blank_column(&path, column);
    // A column of empty cells is a valid table ("not measured"); the fit is what cannot start.
    let shot = load_shot(&path).unwrap();
    let channel = Channel::ALL
        .into_iter()
        .find(|c| c.column() == column)
        .unwrap();
    assert_eq!(shot.count(channel), 0);
    let err = fit_shot(&shot, &FitConfig::default())
        .expect_err("a fit without this channel cannot start");
    assert!(
        matches!(err, FitError::Start { .. }),
        "unexpected error: {err:?}"
    );
    err.to_string()
}

#[test]
fn yaw_channel_entirely_missing() {
    let msg = missing_channel_error("yaw_deg");
    assert!(msg.contains("LIN-CAP.toml"), "names the shot file: {msg}");
    assert!(msg.contains("'yaw_deg'"), "names the channel: {msg}");
    assert!(msg.contains("0 measured values"), "{msg}");
}

#[test]
fn x_channel_entirely_missing() {
    let msg = missing_channel_error("x_m");
    assert!(msg.contains("LIN-CAP.toml"), "names the shot file: {msg}");
    assert!(msg.contains("'x_m'"), "names the channel: {msg}");
    assert!(msg.contains("0 measured values"), "{msg}");
}

// ---------------------------------------------------------------------------------------------
// A fit that runs but does not converge is a status.

#[test]
fn iteration_limit_is_a_status_not_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    let shot = simulated(dir.path(), "", "");
    let cfg_path = write_config(
        dir.path(),
        "one.fit.toml",
        "[settings]\nmax_iterations = 1\nstage1_iterations = 1\n",
    );
    let config = FitConfig::load(&cfg_path).unwrap();
    let fit = fit_shot(&shot, &config).expect("a fit that runs is Ok");
    assert_eq!(fit.status, FitStatus::MaxIterations, "{}", fit.message);
    assert!(!fit.status.is_success());
    assert!(
        fit.flags.iter().any(|f| f.kind == FlagKind::NotConverged),
        "flags: {:?}",
        fit.flags
    );
    assert!(fit.message.contains("iteration limit"), "{}", fit.message);
    // Estimates are still reported.
    assert_eq!(fit.coefficients.len(), 4);
    assert!(fit.coefficients.iter().all(|c| c.value.is_finite()));
}

// ---------------------------------------------------------------------------------------------
// Outliers.

const OUTLIER: &str = r#"
[[outlier]]
station = "S20"
channel = "pitch_deg"
offset = 2.0
"#;

#[test]
fn planted_outlier_is_flagged_then_rejected() {
    let dir = tempfile::tempdir().unwrap();
    let shot = simulated(dir.path(), "", OUTLIER);

    let plain = fit_shot(&shot, &FitConfig::default()).unwrap();
    assert_eq!(plain.status, FitStatus::Converged, "{}", plain.message);
    let s20 = plain.stations.iter().find(|s| s.station == "S20").unwrap();
    assert!(s20.flagged.contains(&"pitch_deg".to_string()), "{s20:?}");
    assert!(
        plain.flags.iter().any(|f| f.kind == FlagKind::Outlier
            && f.message.contains("S20")
            && f.message.contains("pitch_deg")),
        "flags: {:?}",
        plain.flags
    );
    assert!(plain.rejected.is_empty());

    let mut config = FitConfig::default();
    config.settings.reject_outliers = true;
    let clean = fit_shot(&shot, &config).unwrap();
    assert_eq!(clean.status, FitStatus::Converged, "{}", clean.message);
    assert_eq!(clean.rejected, vec!["S20:pitch_deg".to_string()]);
    assert!(clean.flags.iter().any(|f| f.kind == FlagKind::Rejected));
    assert!(clean.n_residuals < plain.n_residuals);
    // Without the 13σ cell the estimates are closer to the truth (both measured in the σ's of the
    // clean fit) and the fit describes the data (χ²_ν near 1).
    let (d_plain, d_clean) = (
        distance_to_truth(&plain, &clean),
        distance_to_truth(&clean, &clean),
    );
    println!("Σz² to truth: with outlier {d_plain:.2}, rejected {d_clean:.2}");
    assert!(d_clean < d_plain, "{d_clean} vs {d_plain}");
    assert!(clean.reduced_chi2 < plain.reduced_chi2);
}

// ---------------------------------------------------------------------------------------------
// Configuration errors name the file and the field.

fn config_error(text: &str) -> (PathBuf, String) {
    let dir = tempfile::tempdir().unwrap();
    let p = write_config(dir.path(), "bad.fit.toml", text);
    let e = FitConfig::load(&p).expect_err("bad configuration accepted");
    let msg = e.to_string();
    assert!(
        msg.contains(&p.display().to_string()),
        "names the file: {msg}"
    );
    (p, msg)
}

/// A wrong type and bytes that are not UTF-8 are reported at their line, as in the other files,
/// by both readers of a configuration (`FitConfig::load`, and `load_config` that `rangefit fit`
/// uses, with and without `[select]`).
#[test]
fn config_errors_give_the_line() {
    use rangefit::fit::studies::select::load_config;
    let dir = tempfile::tempdir().unwrap();
    let typed = write_config(
        dir.path(),
        "typed.fit.toml",
        "[terms]\nCm = [\"a1\"]\n\nmach_ref = \"x\"\n",
    );
    // `mach_ref` after a table belongs to it: an unknown field of [terms] at line 4.
    let wrong = write_config(
        dir.path(),
        "wrong.fit.toml",
        "mach_ref = \"x\"\n[terms]\nCm = [\"a1\"]\n",
    );
    let mut bytes = b"[terms]\nCm = [\"a1\"]\n# \xff\n".to_vec();
    bytes.extend_from_slice(b"\n");
    let binary = dir.path().join("binary.fit.toml");
    std::fs::write(&binary, bytes).unwrap();
    for (path, line) in [
        (&typed, "line 4"),
        (&wrong, "line 1, column 12"),
        (&binary, "line 3"),
    ] {
        let a = FitConfig::load(path)
            .expect_err("bad configuration accepted")
            .to_string();
        let b = load_config(path)
            .expect_err("bad configuration accepted")
            .to_string();
        for msg in [&a, &b] {
            assert!(
                msg.contains(&path.display().to_string()),
                "names the file: {msg}"
            );
            assert!(msg.contains(line), "{line}: {msg}");
            assert!(
                !msg.contains("TOML parse error") && !msg.contains('|'),
                "one line: {msg}"
            );
        }
    }
}

#[test]
fn config_unknown_coefficient() {
    let (_, msg) = config_error("[terms]\nCx = [\"a0\"]\n");
    assert!(msg.contains("terms"), "{msg}");
    assert!(msg.contains("unknown coefficient 'Cx'"), "{msg}");
}

#[test]
fn config_bad_exponent_key() {
    let (_, msg) = config_error("[terms]\nCm = [\"a1\", \"b3\"]\n");
    assert!(msg.contains("terms.Cm"), "{msg}");
    assert!(msg.contains("'b3'"), "{msg}");
    assert!(msg.contains("exponent key"), "{msg}");
}

#[test]
fn config_fixed_term_also_free() {
    let (_, msg) = config_error("[terms]\nCm = [\"a1\"]\n[fixed]\n\"Cm.a1\" = -0.1\n");
    assert!(msg.contains("fixed.\"Cm.a1\""), "{msg}");
    assert!(msg.contains("also listed as free"), "{msg}");
}

#[test]
fn config_bounds_on_a_term_not_free() {
    let (_, msg) = config_error("[terms]\nCm = [\"a1\"]\n[bounds]\n\"Cm.a3\" = [0.0, 1.0]\n");
    assert!(msg.contains("bounds.\"Cm.a3\""), "{msg}");
    assert!(msg.contains("not in [terms]"), "{msg}");
}

#[test]
fn config_bounds_lower_not_below_upper() {
    let (_, msg) = config_error("[terms]\nCm = [\"a1\"]\n[bounds]\n\"Cm.a1\" = [0.0, -1.0]\n");
    assert!(msg.contains("bounds.\"Cm.a1\""), "{msg}");
    assert!(msg.contains("lower < upper"), "{msg}");
    let (_, msg) = config_error("[terms]\nCm = [\"a1\"]\n[bounds]\n\"Cm.a1\" = [0.5, 0.5]\n");
    assert!(msg.contains("lower < upper"), "equal bounds: {msg}");
}

#[test]
fn config_unknown_initial_key() {
    let (_, msg) = config_error("[initial]\nspin_rad_s = 10.0\n");
    assert!(msg.contains("initial.spin_rad_s"), "{msg}");
    assert!(msg.contains("unknown state parameter"), "{msg}");
    assert!(msg.contains("p_rad_s"), "lists the valid names: {msg}");
}

#[test]
fn config_unknown_field() {
    let (_, msg) = config_error("mach_ref = 2.5\nmach_reference = 2.5\n");
    assert!(msg.contains("mach_reference"), "{msg}");
    assert!(msg.contains("unknown field"), "{msg}");
    let (_, msg) = config_error("[settings]\nmax_iteration = 10\n");
    assert!(
        msg.contains("max_iteration"),
        "unknown settings field: {msg}"
    );
    assert!(msg.contains("unknown field"), "{msg}");
}

// ---------------------------------------------------------------------------------------------
// Bounds and constraints.

#[test]
fn bound_excluding_the_truth_is_active() {
    let dir = tempfile::tempdir().unwrap();
    let shot = simulated(dir.path(), "", "");
    // Truth Cm.a1 = −0.12; a bound of [−0.10, 0] excludes it (by far more than its σ).
    let cfg = write_config(
        dir.path(),
        "bound.fit.toml",
        "[bounds]\n\"Cm.a1\" = [-0.10, 0.0]\n",
    );
    let fit = fit_shot(&shot, &FitConfig::load(&cfg).unwrap()).unwrap();
    let cm = fit.term("Cm.a1").unwrap();
    assert!(
        (cm.value - -0.10).abs() <= ON_BOUND_REL * 0.10,
        "Cm.a1 = {} should sit at the bound −0.10",
        cm.value
    );
    assert!(cm.at_bound, "{cm:?}");
    assert_eq!(cm.sigma, None, "a term at its bound has no σ");
    assert_eq!(cm.ci95, None);
    assert!(fit.flags.iter().any(|f| f.kind == FlagKind::AtBound));
    assert!(
        !fit.correlation.names.iter().any(|n| n == "Cm.a1"),
        "left out of the covariance: {:?}",
        fit.correlation.names
    );
    // The other terms keep their σ.
    assert!(fit.term("CA.a0").unwrap().sigma.is_some());
}

#[test]
fn linear_constraint_is_honoured() {
    let dir = tempfile::tempdir().unwrap();
    let shot = simulated(dir.path(), "", "");
    let free = fit_shot(&shot, &FitConfig::default()).unwrap();
    assert_eq!(free.status, FitStatus::Converged, "{}", free.message);
    // Cm.a1 + 0.5·CN.a1 ≤ le, with le 0.01 below the unconstrained fit's value (≫ its σ), so the
    // constraint is active.
    let combo = |f: &FitResult| value(f, "Cm.a1") + 0.5 * value(f, "CN.a1");
    let le = combo(&free) - 0.01;
    let cfg = write_config(
        dir.path(),
        "constraint.fit.toml",
        &format!("[[constraint]]\nterms = {{ \"Cm.a1\" = 1.0, \"CN.a1\" = 0.5 }}\nle = {le}\n"),
    );
    let fit = fit_shot(&shot, &FitConfig::load(&cfg).unwrap()).unwrap();
    assert!(
        matches!(fit.status, FitStatus::Converged | FitStatus::Stalled),
        "{:?}: {}",
        fit.status,
        fit.message
    );
    let c = combo(&fit);
    println!(
        "constraint: free {:.6}, le {le:.6}, constrained {c:.6}",
        combo(&free)
    );
    assert!(c <= le + CONSTRAINT_SLACK, "{c} > {le}");
    // Active: the constrained optimum lies on it, not strictly inside.
    assert!(c >= le - 1e-4, "{c} is well inside the constraint {le}");
}
