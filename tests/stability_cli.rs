//! `rangefit stability`: outputs of a fit, a compare table, and bad input with clear messages.

use rangefit::fit::{fit_shot, FitConfig};
use rangefit::input::load_shot;
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn fit_json(dir: &Path) -> PathBuf {
    let shot = load_shot(&root().join("tests/data/reference/REF-CAP-01.toml")).unwrap();
    let config = FitConfig::load(&root().join("tests/data/ref-cap-01.fit.toml")).unwrap();
    let fit = fit_shot(&shot, &config).unwrap();
    let p = dir.join("REF-CAP-01.fit.json");
    std::fs::write(&p, serde_json::to_string_pretty(&fit).unwrap()).unwrap();
    p
}

fn run(args: &[&str]) -> (bool, String, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_rangefit"))
        .args(args)
        .output()
        .unwrap();
    (
        o.status.success(),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn writes_json_csv_figures_and_compares() {
    let dir = tempfile::tempdir().unwrap();
    let fit = fit_json(dir.path());
    let out = dir.path().join("out");
    let table = root().join("ranges/forced-oscillation/deployable-capsule-45deg-cfd.csv");
    let (ok, stdout, stderr) = run(&[
        "stability",
        fit.to_str().unwrap(),
        "--mach",
        "1.6,2.0,2.5",
        "--amplitudes",
        "2,5,10",
        "--compare",
        table.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{stdout}\n{stderr}");
    let json: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("REF-CAP-01.stability.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(json["source"], "REF-CAP-01");
    assert_eq!(json["table"].as_array().unwrap().len(), 9);
    for k in [
        "mach",
        "amplitude_deg",
        "cmqs_eff",
        "cmqs_eff_sigma",
        "cmqs_circular",
        "xi",
        "xi_sigma",
        "growth_per_m",
        "extrapolated",
    ] {
        assert!(json["table"][0].get(k).is_some(), "table field {k}");
    }
    for k in ["mass_kg", "diameter_m", "iyy_kg_m2"] {
        assert!(json["body"][k].is_number(), "body.{k}");
    }
    let lc = json["limit_cycles"].as_array().unwrap();
    assert_eq!(lc.len(), 3, "one stable limit cycle per Mach");
    // Beyond the measured 12.7°: extrapolated.
    assert!(lc
        .iter()
        .all(|l| l["extrapolated"] == true && l["stable"] == true));
    assert_eq!(json["comparison"].as_array().unwrap().len(), 12);
    let csv = std::fs::read_to_string(out.join("REF-CAP-01.stability.csv")).unwrap();
    assert_eq!(csv.lines().count(), 10);
    for f in ["damping", "xi", "limit-cycles"] {
        let p = out.join(format!("REF-CAP-01-stability-{f}.png"));
        assert!(
            std::fs::metadata(&p).unwrap().len() > 10_000,
            "{}",
            p.display()
        );
    }
    assert!(stdout.contains("limit cycles"), "{stdout}");
}

#[test]
fn bad_input_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let fit = fit_json(dir.path());
    let bad = dir.path().join("bad.csv");
    std::fs::write(
        &bad,
        "mach,amplitude_deg,cmqs,cmqs_sigma,source\n2.0,5,-0.3,,cfd\n2.0,n/a,-0.3,,cfd\n",
    )
    .unwrap();
    let (ok, _, err) = run(&[
        "stability",
        fit.to_str().unwrap(),
        "--compare",
        bad.to_str().unwrap(),
    ]);
    assert!(!ok);
    assert!(
        err.contains("bad.csv: line 3: column 'amplitude_deg': expected a number, found \"n/a\""),
        "{err}"
    );
    std::fs::write(&bad, "mach,amplitude_deg,cmqs\n2.0,5,-0.3\n").unwrap();
    let (ok, _, err) = run(&[
        "stability",
        fit.to_str().unwrap(),
        "--compare",
        bad.to_str().unwrap(),
    ]);
    assert!(!ok);
    assert!(err.contains("line 1: missing column 'cmqs_sigma'"), "{err}");
    let (ok, _, err) = run(&["stability", fit.to_str().unwrap(), "--amplitudes", "5,95"]);
    assert!(!ok);
    assert!(err.contains("--amplitudes"), "{err}");
    let junk = dir.path().join("junk.json");
    std::fs::write(&junk, "{\"shot\": 3}").unwrap();
    let (ok, _, err) = run(&["stability", junk.to_str().unwrap()]);
    assert!(!ok);
    assert!(
        err.contains(
            "junk.json: JSON that is not a rangefit result; expected a fit result (<id>.fit.json)"
        ),
        "{err}"
    );
}

/// A group result: `--uncertainty` picks the shared terms' covariance (total by default), says which
/// on stdout and in the JSON, and a wrong value is refused naming the flag.
#[test]
fn group_uncertainty_is_chosen_and_said() {
    let dir = tempfile::tempdir().unwrap();
    let group = root().join("report/repeatability/all-shots.group.json");
    let mut sigma = vec![];
    for (flag, word) in [
        (None, "total"),
        (Some("total"), "total"),
        (Some("statistical"), "statistical"),
    ] {
        let out = dir.path().join(word);
        let mut args = vec![
            "stability",
            group.to_str().unwrap(),
            "--mach",
            "2.3",
            "--out",
            out.to_str().unwrap(),
        ];
        if let Some(f) = flag {
            args.extend(["--uncertainty", f]);
        }
        let (ok, stdout, stderr) = run(&args);
        assert!(ok, "{stderr}");
        assert!(
            stdout.contains(&format!("(--uncertainty {word})")),
            "{stdout}"
        );
        let json: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(out.join("all-shots.stability.json")).unwrap(),
        )
        .unwrap();
        assert_eq!(json["uncertainty"], word);
        sigma.push(json["table"][0]["cmqs_eff_sigma"].as_f64().unwrap());
    }
    // The bundled group scatters (τ of Cmqs.a0 clear of 0): the total σ is the wider.
    assert_eq!(sigma[0], sigma[1]);
    assert!(sigma[0] > 1.5 * sigma[2], "{sigma:?}");
    let (ok, _, stderr) = run(&[
        "stability",
        group.to_str().unwrap(),
        "--uncertainty",
        "both",
    ]);
    assert!(!ok);
    assert!(
        stderr.contains("--uncertainty") && stderr.contains("statistical"),
        "{stderr}"
    );
}

/// The limit-cycle question: `--up-to` is said and written; the answer per Mach has the issue's
/// fields; the same seed gives the same JSON on one thread and on two; bad `--up-to` and
/// `--samples` are named.
#[test]
fn the_limit_cycle_answer_is_written_and_said() {
    let dir = tempfile::tempdir().unwrap();
    let fit = fit_json(dir.path());
    let ask = |out: &str, threads: &str, up_to: &str| {
        let o = Command::new(env!("CARGO_BIN_EXE_rangefit"))
            .args([
                "stability",
                fit.to_str().unwrap(),
                "--up-to",
                up_to,
                "--out",
                dir.path().join(out).to_str().unwrap(),
            ])
            .env("RAYON_NUM_THREADS", threads)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let text = String::from_utf8_lossy(&o.stdout).into_owned();
        let json = std::fs::read_to_string(dir.path().join(out).join("REF-CAP-01.stability.json"))
            .unwrap();
        (text, json)
    };
    let (text, json) = ask("a", "1", "35");
    let (_, json2) = ask("b", "2", "35");
    assert_eq!(json, json2, "the answer depends on the thread count");
    assert!(
        text.contains("limit cycles below 35.0° (as asked (--up-to)"),
        "{text}"
    );
    assert!(text.contains("stable limit cycle at"), "{text}");
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    let answers = v["limit_cycles_answer"].as_array().unwrap();
    assert_eq!(answers.len(), v["machs"].as_array().unwrap().len());
    for a in answers {
        for k in [
            "mach",
            "answer",
            "p_cycle",
            "up_to_deg",
            "decided_up_to_deg",
            "cycles",
        ] {
            assert!(a.get(k).is_some(), "no {k} in {a}");
        }
        assert_eq!(a["up_to_deg"], 35.0);
        let c = &a["cycles"][0];
        for k in ["amplitude_deg", "stable", "p05", "p50", "p95"] {
            assert!(c.get(k).is_some(), "no {k} in {c}");
        }
        let (p05, p95) = (c["p05"].as_f64().unwrap(), c["p95"].as_f64().unwrap());
        assert!(p05 < p95 && p95 <= 35.0);
    }
    assert_eq!(v["limit_cycle_question"]["up_to_from"], "user");
    // Over the whole range the point estimate's cycle near 26° is all but certain.
    let (text, _) = ask("c", "2", "90");
    assert!(text.contains("P(cycle below 90.0°) > 0.99"), "{text}");
    for (args, field) in [
        (vec!["--up-to", "0"], "--up-to"),
        (vec!["--up-to", "120"], "--up-to"),
        (vec!["--samples", "10"], "--samples"),
    ] {
        let mut a = vec!["stability", fit.to_str().unwrap()];
        a.extend(args);
        let (ok, _, stderr) = run(&a);
        assert!(!ok && stderr.contains(field), "{stderr}");
    }
}
