//! The command line, run as a user would: the `rangefit` binary in a temporary folder. One test per
//! command and per malformed input, asserting the exit code, the files written and the message.

mod common;
use common::cli::{capsule_config, code, copy_example, rangefit, stderr, stdout};
use common::root as manifest;

use serde_json::Value;
use std::path::Path;
use std::process::Output;

/// Simulate the example capsule spec (optionally with extra TOML appended) into `dir/out`.
fn simulate(dir: &Path, extra: &str) -> Output {
    let text = std::fs::read_to_string(manifest().join("ranges/examples/specs/EX-CAP-01.toml"))
        .unwrap()
        + extra;
    std::fs::write(dir.join("spec.toml"), text).unwrap();
    rangefit(dir, &["simulate", "spec.toml", "--out", "out"])
}

#[test]
fn check_good_shot() {
    let dir = tempfile::tempdir().unwrap();
    copy_example(dir.path());
    let o = rangefit(dir.path(), &["check", "EX-CAP-01.toml"]);
    assert_eq!(code(&o), 0, "stderr: {}", stderr(&o));
    let out = stdout(&o);
    assert!(out.contains("EX-CAP-01"), "{out}");
    assert!(
        out.contains("facility arf-207m"),
        "names the facility: {out}"
    );
}

#[test]
fn check_broken_shot_names_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    copy_example(dir.path());
    // Line 5 of the table (4th data row): a pitch that is not a number.
    let csv = dir.path().join("EX-CAP-01.csv");
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let mut cells: Vec<String> = lines[4].split(',').map(String::from).collect();
    cells[5] = "n/a".into();
    lines[4] = cells.join(",");
    std::fs::write(&csv, lines.join("\n") + "\n").unwrap();

    let o = rangefit(dir.path(), &["check", "EX-CAP-01.toml"]);
    assert_ne!(code(&o), 0);
    let err = stderr(&o);
    assert!(err.contains("EX-CAP-01.csv"), "names the file: {err}");
    assert!(err.contains("line 5"), "names the line: {err}");
    assert!(err.contains("pitch_deg"), "names the column: {err}");
    assert!(err.contains("n/a"), "shows the value: {err}");
}

#[test]
fn simulate_writes_the_three_files() {
    let dir = tempfile::tempdir().unwrap();
    let o = simulate(dir.path(), "");
    assert_eq!(code(&o), 0, "stderr: {}", stderr(&o));
    let out = dir.path().join("out");
    for f in ["EX-CAP-01.toml", "EX-CAP-01.csv", "EX-CAP-01.truth.json"] {
        assert!(
            out.join(f).is_file(),
            "{f} not written; stdout: {}",
            stdout(&o)
        );
        assert!(stdout(&o).contains(f), "reports {f}: {}", stdout(&o));
    }
    // The written shot is valid.
    let c = rangefit(dir.path(), &["check", "out/EX-CAP-01.toml"]);
    assert_eq!(code(&c), 0, "stderr: {}", stderr(&c));
}

fn fit_json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn fit_writes_json_and_residuals() {
    let dir = tempfile::tempdir().unwrap();
    assert_eq!(code(&simulate(dir.path(), "")), 0);
    let cfg = capsule_config();
    let o = rangefit(
        dir.path(),
        &[
            "fit",
            "out/EX-CAP-01.toml",
            "--config",
            &cfg,
            "--out",
            "fits",
        ],
    );
    assert_eq!(
        code(&o),
        0,
        "stdout: {}\nstderr: {}",
        stdout(&o),
        stderr(&o)
    );
    let fits = dir.path().join("fits");
    let j = fit_json(&fits.join("EX-CAP-01.fit.json"));
    for k in [
        "shot",
        "status",
        "iterations",
        "mach_ref",
        "reduced_chi2",
        "coefficients",
        "initial_state",
        "residual_rms",
        "correlation",
        "flags",
        "mach_range",
        "reynolds_range",
    ] {
        assert!(j.get(k).is_some(), "field '{k}' missing");
    }
    assert_eq!(j["shot"], "EX-CAP-01");
    assert_eq!(j["status"], "converged");
    assert!(j["iterations"].as_u64().unwrap() > 0);
    assert_eq!(j["mach_ref"].as_f64().unwrap(), 2.5);
    let chi2 = j["reduced_chi2"].as_f64().unwrap();
    assert!(chi2 > 0.5 && chi2 < 2.0, "χ²_ν = {chi2}");
    let coefs = j["coefficients"].as_array().unwrap();
    assert_eq!(coefs.len(), 8);
    for c in coefs {
        for k in [
            "name",
            "coefficient",
            "alpha_power",
            "mach_power",
            "value",
            "sigma",
            "fixed",
            "at_bound",
        ] {
            assert!(c.get(k).is_some(), "coefficient field '{k}' missing: {c}");
        }
        assert!(c["value"].is_f64());
        assert!(c["sigma"].as_f64().unwrap() > 0.0, "{c}");
        assert_eq!(c["fixed"], false);
        assert_eq!(c["at_bound"], false);
    }
    assert!(coefs.iter().any(|c| c["name"] == "Cma1"
        && c["coefficient"] == "Cm"
        && c["alpha_power"] == 1
        && c["mach_power"] == 0));
    let names = j["correlation"]["names"].as_array().unwrap();
    let matrix = j["correlation"]["matrix"].as_array().unwrap();
    assert_eq!(matrix.len(), names.len());
    assert!(matrix
        .iter()
        .all(|row| row.as_array().unwrap().len() == names.len()));
    assert!(j["initial_state"]["values"].as_array().unwrap().len() == 12);
    for k in ["mach_range", "reynolds_range"] {
        let r = j[k].as_array().unwrap();
        assert_eq!(r.len(), 2);
        assert!(
            r[0].as_f64().unwrap() <= r[1].as_f64().unwrap(),
            "{k}: {r:?}"
        );
    }
    assert!(j["residual_rms"]["pitch_deg"].as_f64().unwrap() > 0.0);
    assert!(j["flags"].is_array());

    let csv = std::fs::read_to_string(fits.join("EX-CAP-01.residuals.csv")).unwrap();
    let mut lines = csv.lines();
    let header = lines.next().unwrap();
    assert!(header.starts_with("station,t_s,"), "{header}");
    assert!(
        header.contains("res_pitch_deg") && header.contains("rejected"),
        "{header}"
    );
    assert_eq!(lines.count(), 50, "one row per station");
}

#[test]
fn fit_of_a_missing_file_exits_2() {
    let dir = tempfile::tempdir().unwrap();
    let o = rangefit(dir.path(), &["fit", "no-such-shot.toml", "-q"]);
    assert_eq!(code(&o), 2, "stderr: {}", stderr(&o));
    let err = stderr(&o);
    assert!(err.contains("no-such-shot.toml"), "names the file: {err}");
    assert!(err.contains("cannot read"), "says what is wrong: {err}");
    assert!(
        !dir.path().join("no-such-shot.fit.json").exists(),
        "no result for a missing shot"
    );
}

#[test]
fn fit_with_a_bad_config_exits_2_naming_the_field() {
    let dir = tempfile::tempdir().unwrap();
    copy_example(dir.path());
    std::fs::write(dir.path().join("bad.fit.toml"), "[terms]\nCm = [\"q1\"]\n").unwrap();
    let o = rangefit(
        dir.path(),
        &["fit", "EX-CAP-01.toml", "--config", "bad.fit.toml", "-q"],
    );
    assert_ne!(code(&o), 0);
    let err = stderr(&o);
    assert!(
        err.contains("bad.fit.toml") && err.contains("terms.Cm"),
        "{err}"
    );
}

#[test]
fn fit_reject_outliers_lists_the_rejected_stations() {
    let dir = tempfile::tempdir().unwrap();
    let o = simulate(
        dir.path(),
        "\n[[outlier]]\nstation = \"S20\"\nchannel = \"pitch_deg\"\noffset = 2.0\n",
    );
    assert_eq!(code(&o), 0, "stderr: {}", stderr(&o));
    let cfg = capsule_config();
    let o = rangefit(
        dir.path(),
        &[
            "fit",
            "out/EX-CAP-01.toml",
            "--config",
            &cfg,
            "--out",
            "fits",
            "--reject-outliers",
        ],
    );
    assert_eq!(
        code(&o),
        0,
        "stdout: {}\nstderr: {}",
        stdout(&o),
        stderr(&o)
    );
    let out = stdout(&o);
    assert!(
        out.contains("S20:pitch_deg"),
        "summary lists the rejection: {out}"
    );
    let j = fit_json(&dir.path().join("fits/EX-CAP-01.fit.json"));
    let rejected: Vec<&str> = j["rejected"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert_eq!(rejected, ["S20:pitch_deg"]);
    let csv = std::fs::read_to_string(dir.path().join("fits/EX-CAP-01.residuals.csv")).unwrap();
    let s20 = csv.lines().find(|l| l.starts_with("S20,")).unwrap();
    assert!(s20.ends_with(",pitch_deg"), "rejected column of S20: {s20}");
}
