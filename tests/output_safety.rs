//! Outputs that never lose a good result (issue 37): an output folder that cannot be written
//! fails before any fitting (flying, planning) with its own exit status and one message; a rerun
//! that does not converge keeps the converged result of the same shot; and `stability`, `flight`
//! and `report` refuse a fit that did not converge unless `--allow-unconverged`.

mod common;
use common::cli::{code, copy_example, rangefit, stderr};

#[test]
fn an_output_folder_that_cannot_be_written_fails_before_fitting() {
    let dir = tempfile::tempdir().unwrap();
    let shot = copy_example(dir.path());
    // A path under a regular file is no folder whoever runs the test (a read-only folder is
    // writable by root, as CI runs).
    let blocker = dir.path().join("not-a-folder");
    std::fs::write(&blocker, "x").unwrap();
    let out = blocker.join("fits");
    let t0 = std::time::Instant::now();
    let o = rangefit(
        dir.path(),
        &[
            "fit",
            shot.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
    );
    let elapsed = t0.elapsed().as_secs_f64();
    let err = stderr(&o);
    assert_eq!(code(&o), 3, "{err}");
    assert!(
        err.contains("cannot write") && err.contains("not-a-folder"),
        "{err}"
    );
    // One message: the system's reason once, not repeated by a context chain.
    let reason = err.trim().rsplit(": ").next().unwrap().to_string();
    assert_eq!(err.matches(&reason).count(), 1, "{err}");
    // Nothing was fitted: no summary on standard output.
    assert!(common::cli::stdout(&o).is_empty());
    assert!(elapsed < 5.0, "failed after {elapsed} s: it fitted first");
}

#[test]
fn a_rerun_that_does_not_converge_keeps_the_converged_result() {
    let dir = tempfile::tempdir().unwrap();
    let shot = copy_example(dir.path());
    let out = dir.path().join("fits");
    let o = rangefit(
        dir.path(),
        &[
            "fit",
            shot.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
    );
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let json = out.join("EX-CAP-01.fit.json");
    let before = std::fs::read(&json).unwrap();
    // The same shot with an iteration limit it cannot converge in.
    let cfg = dir.path().join("short.fit.toml");
    std::fs::write(
        &cfg,
        "[settings]\nmax_iterations = 1\nstage1_iterations = 1\n",
    )
    .unwrap();
    let o = rangefit(
        dir.path(),
        &[
            "fit",
            shot.to_str().unwrap(),
            "--config",
            cfg.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
    );
    let err = stderr(&o);
    assert_eq!(code(&o), 1, "{err}");
    assert_eq!(
        std::fs::read(&json).unwrap(),
        before,
        "the converged result was replaced"
    );
    let alt = out.join("EX-CAP-01.unconverged.fit.json");
    let failed: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&alt).unwrap()).unwrap();
    assert_ne!(failed["status"], "converged");
    assert!(out.join("EX-CAP-01.unconverged.residuals.csv").exists());
    assert!(err.contains("is kept"), "{err}");
}

#[test]
fn a_campaign_into_a_folder_that_cannot_be_written_fails_before_fitting() {
    let dir = tempfile::tempdir().unwrap();
    let blocker = dir.path().join("not-a-folder");
    std::fs::write(&blocker, "x").unwrap();
    let out = blocker.join("report");
    let campaign = common::root().join("ranges/campaign/capsule.campaign.toml");
    let o = rangefit(
        dir.path(),
        &[
            "campaign",
            campaign.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
    );
    let err = stderr(&o);
    assert_eq!(code(&o), 3, "{err}");
    assert!(
        err.contains("cannot write") && !err.contains("C-01"),
        "{err}"
    );
}

#[test]
fn stability_flight_and_report_refuse_a_fit_that_did_not_converge_unless_allowed() {
    let dir = tempfile::tempdir().unwrap();
    let shot = copy_example(dir.path());
    let cfg = dir.path().join("short.fit.toml");
    std::fs::write(
        &cfg,
        "[settings]\nmax_iterations = 1\nstage1_iterations = 1\n",
    )
    .unwrap();
    let out = dir.path().join("fits");
    let o = rangefit(
        dir.path(),
        &[
            "fit",
            shot.to_str().unwrap(),
            "--config",
            cfg.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
    );
    assert_eq!(code(&o), 1, "{}", stderr(&o));
    let json = out.join("EX-CAP-01.fit.json");
    let o = rangefit(
        dir.path(),
        &["stability", json.to_str().unwrap(), "--samples", "200"],
    );
    let err = stderr(&o);
    assert_ne!(code(&o), 0, "{err}");
    assert!(
        err.contains("did not converge") && err.contains("--allow-unconverged"),
        "{err}"
    );
    let o = rangefit(
        dir.path(),
        &[
            "stability",
            json.to_str().unwrap(),
            "--samples",
            "200",
            "--allow-unconverged",
        ],
    );
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let st: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("EX-CAP-01.stability.json")).unwrap(),
    )
    .unwrap();
    let notes = st["notes"].as_array().unwrap();
    assert!(
        notes
            .iter()
            .any(|n| n.as_str().unwrap().contains("--allow-unconverged")),
        "{notes:?}"
    );

    // `flight` refuses it as its aerodynamic source (a bad source: exit 2), and with the flag
    // flies it and says so first among its warnings.
    let flight = dir.path().join("short.flight.toml");
    std::fs::write(
        &flight,
        format!(
            "[vehicle]\nmass_kg = 3.0\ndiameter_m = 0.07\nixx_kg_m2 = 0.0015\niyy_kg_m2 = 0.0012\n\n\
             [planet]\nname = \"earth\"\n\n[entry]\naltitude_m = 1000.0\nspeed_m_s = 600.0\n\
             flight_path_deg = -5.0\nalpha_t_deg = 3.0\n\n[aero]\nsource = {:?}\n\n[stop]\ntime_s = 0.2\n",
            json.to_str().unwrap()
        ),
    )
    .unwrap();
    let fout = dir.path().join("flight");
    let args = [
        "flight",
        flight.to_str().unwrap(),
        "--out",
        fout.to_str().unwrap(),
    ];
    let o = rangefit(dir.path(), &args);
    let err = stderr(&o);
    assert_eq!(code(&o), 2, "{err}");
    assert!(
        err.contains("aero.source")
            && err.contains("did not converge")
            && err.contains("--allow-unconverged"),
        "{err}"
    );
    let o = rangefit(dir.path(), &[&args[..], &["--allow-unconverged"]].concat());
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let f: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(fout.join("flight.json")).unwrap()).unwrap();
    let first = f["warnings"][0].as_str().unwrap();
    assert!(first.contains("flown with --allow-unconverged"), "{first}");

    // `report` too; with the flag it writes the report (whose summary states the status).
    let o = rangefit(dir.path(), &["report", json.to_str().unwrap()]);
    let err = stderr(&o);
    assert_ne!(code(&o), 0, "{err}");
    assert!(err.contains("did not converge"), "{err}");
    let o = rangefit(
        dir.path(),
        &["report", json.to_str().unwrap(), "--allow-unconverged"],
    );
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert!(out.join("EX-CAP-01-report.pdf").is_file());
}

/// `flight` and `plan` check their output folder before they fly or plan, and write their files
/// before they print their answer: an output path under a file fails with the I/O status and
/// nothing on standard output.
#[test]
fn flight_and_plan_into_a_folder_that_cannot_be_written_fail_first() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = tempfile::tempdir().unwrap();
    let blocker = dir.path().join("not-a-folder");
    std::fs::write(&blocker, "x").unwrap();
    let out = blocker.join("out");
    for (cmd, file) in [
        ("flight", "ranges/flight/mars-entry.flight.toml"),
        ("plan", "ranges/examples/plan/capsule.plan.toml"),
    ] {
        let f = root.join(file);
        assert!(f.is_file(), "{}", f.display());
        let o = rangefit(
            root,
            &[cmd, f.to_str().unwrap(), "--out", out.to_str().unwrap()],
        );
        let err = stderr(&o);
        assert_eq!(code(&o), 3, "{cmd}: {err}");
        assert!(err.contains("cannot write"), "{cmd}: {err}");
        assert!(common::cli::stdout(&o).is_empty(), "{cmd}");
    }
}
