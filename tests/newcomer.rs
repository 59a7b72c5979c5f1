//! What a new user trips over (issue 25), one test per item: a closed pipe loses nothing, `check`
//! rejects what `fit` rejects, `--compare` compares only where the fit has data, wrong-kind files
//! and bad numbers are named in words, a campaign's unknown group member stops it before the
//! first fit, and the bundled facilities are found without the source tree.

mod common;
use common::cli::{capsule_config, code, copy_example, rangefit, stderr, stdout};
use common::root;

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

/// Fit EX-CAP-01 with the capsule's terms into `dir/out`; the fit result's path.
fn fit_example(dir: &Path) -> PathBuf {
    copy_example(dir);
    let cfg = capsule_config();
    let o = rangefit(
        dir,
        &[
            "fit",
            "EX-CAP-01.toml",
            "--config",
            &cfg,
            "--out",
            "out",
            "-q",
        ],
    );
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    dir.join("out/EX-CAP-01.fit.json")
}

/// Run `rangefit ARGS…` with standard output a pipe whose reader has already gone, as in
/// `rangefit … | head` once head has quit.
fn run_into_closed_pipe(dir: &Path, args: &[&str]) -> Output {
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    Command::new(env!("CARGO_BIN_EXE_rangefit"))
        .args(args)
        .current_dir(dir)
        .stdout(writer)
        .stderr(Stdio::piped())
        .output()
        .expect("the binary runs")
}

/// Item 1: a closed standard output stops the printing, not the command: every file is written
/// and the exit status is the usual one.
#[test]
fn a_closed_pipe_loses_no_file() {
    let dir = tempfile::tempdir().unwrap();
    copy_example(dir.path());
    let cfg = capsule_config();
    let o = run_into_closed_pipe(
        dir.path(),
        &[
            "fit",
            "EX-CAP-01.toml",
            "--config",
            &cfg,
            "--out",
            "out",
            "--report",
        ],
    );
    let err = stderr(&o);
    assert_eq!(code(&o), 0, "{err}");
    assert!(!err.contains("panicked"), "{err}");
    let out = dir.path().join("out");
    for f in [
        "EX-CAP-01.fit.json",
        "EX-CAP-01.residuals.csv",
        "EX-CAP-01-report.pdf",
    ] {
        assert!(out.join(f).is_file(), "{f} written");
    }
    let pngs = std::fs::read_dir(&out)
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .path()
                .extension()
                .is_some_and(|x| x == "png")
        })
        .count();
    assert_eq!(pngs, 8, "the eight figures");

    let o = run_into_closed_pipe(dir.path(), &["stability", "out/EX-CAP-01.fit.json"]);
    let err = stderr(&o);
    assert_eq!(code(&o), 0, "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(out.join("EX-CAP-01.stability.json").is_file());
    assert!(out.join("EX-CAP-01-stability-xi.png").is_file());

    // The README's main job, into a closed pipe: every output and the report.
    let campaign = root().join("ranges/campaign/capsule.campaign.toml");
    let o = run_into_closed_pipe(
        dir.path(),
        &["campaign", campaign.to_str().unwrap(), "--out", "campaign"],
    );
    let err = stderr(&o);
    assert_eq!(code(&o), 0, "{err}");
    assert!(!err.contains("panicked"), "{err}");
    for f in [
        "summary.csv",
        "groups.json",
        "database.csv",
        "campaign-report.pdf",
    ] {
        assert!(dir.path().join("campaign").join(f).is_file(), "{f} written");
    }
}

/// Item 2: `check` runs the checks `fit` makes before fitting. A table without its `z_m` column
/// loads, but the fit cannot start: both say so, and `check` exits 1.
#[test]
fn check_rejects_what_fit_rejects() {
    let dir = tempfile::tempdir().unwrap();
    copy_example(dir.path());
    let csv = dir.path().join("EX-CAP-01.csv");
    let table = std::fs::read_to_string(&csv).unwrap();
    let without_z: Vec<String> = table
        .lines()
        .map(|l| {
            let mut cells: Vec<&str> = l.split(',').collect();
            cells.remove(4); // station,t_s,x_m,y_m,z_m,…
            cells.join(",")
        })
        .collect();
    assert!(without_z[0].starts_with("station,t_s,x_m,y_m,pitch_deg"));
    std::fs::write(&csv, without_z.join("\n") + "\n").unwrap();

    let check = rangefit(dir.path(), &["check", "EX-CAP-01.toml"]);
    let fit = rangefit(dir.path(), &["fit", "EX-CAP-01.toml", "--out", "out"]);
    assert_eq!(code(&fit), 2, "fit rejects it: {}", stderr(&fit));
    assert_eq!(code(&check), 1, "check rejects it too: {}", stdout(&check));
    let err = stderr(&check);
    assert!(
        err.contains("EX-CAP-01.toml") && err.contains("z_m"),
        "{err}"
    );

    // A configuration that asks for more terms than the stations can carry: check with it fails
    // as the fit with it does.
    // The header and ten stations.
    let ten: Vec<&str> = table.lines().take(11).collect();
    std::fs::write(&csv, ten.join("\n") + "\n").unwrap();
    let cfg = capsule_config();
    let check = rangefit(dir.path(), &["check", "EX-CAP-01.toml", "--config", &cfg]);
    let fit = rangefit(
        dir.path(),
        &["fit", "EX-CAP-01.toml", "--config", &cfg, "--out", "out"],
    );
    assert_eq!(code(&fit), 2, "{}", stderr(&fit));
    assert_eq!(code(&check), 1, "{}", stdout(&check));
    assert!(stderr(&check).contains("too few"), "{}", stderr(&check));
    // And the default model on the same ten stations is fine for both.
    let check = rangefit(dir.path(), &["check", "EX-CAP-01.toml"]);
    assert_eq!(code(&check), 0, "{}", stderr(&check));
}

/// Item 3: each row of a compared table at its own Mach number; rows at Mach numbers the fit does
/// not cover get no z-score and are said to be outside.
#[test]
fn compare_rows_outside_the_fits_mach_range_get_no_z_score() {
    let dir = tempfile::tempdir().unwrap();
    let fit = fit_example(dir.path());
    let table = root().join("ranges/forced-oscillation/deployable-capsule-45deg-cfd.csv");
    let o = rangefit(
        dir.path(),
        &[
            "stability",
            fit.to_str().unwrap(),
            "--compare",
            table.to_str().unwrap(),
        ],
    );
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let out = stdout(&o);
    let json: Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("out/EX-CAP-01.stability.json")).unwrap(),
    )
    .unwrap();
    let fit_json: Value = serde_json::from_str(&std::fs::read_to_string(&fit).unwrap()).unwrap();
    let lo = fit_json["mach_range"][0].as_f64().unwrap();
    let hi = fit_json["mach_range"][1].as_f64().unwrap();
    let rows = json["comparison"].as_array().unwrap();
    let (mut inside, mut outside) = (0, 0);
    for r in rows {
        let m = r["mach"].as_f64().unwrap();
        let out_of_range = m < lo || m > hi;
        assert_eq!(r["outside_mach_range"].as_bool(), Some(out_of_range), "{r}");
        if out_of_range {
            outside += 1;
        } else {
            inside += 1;
        }
        // The bundled table has no σ, so a z-score needs the fit's σ alone; outside, none.
        assert_eq!(r["difference_sigma"].is_null(), out_of_range, "{r}");
    }
    assert!(
        inside > 0 && outside > 0,
        "{inside} inside, {outside} outside"
    );
    assert_eq!(
        out.matches("outside the fit's Mach range").count(),
        outside,
        "{out}"
    );
    assert!(json["notes"].is_array(), "notes always present");
}

/// Item 4: a file of the wrong kind is named with what to pass instead, and no Rust type name or
/// debug form reaches a message.
#[test]
fn wrong_kind_files_and_bad_numbers_are_named_in_words() {
    let dir = tempfile::tempdir().unwrap();
    let fit = fit_example(dir.path());
    let stability = |file: &Path| {
        let o = rangefit(dir.path(), &["stability", file.to_str().unwrap()]);
        assert_eq!(code(&o), 2, "{}", stdout(&o));
        stderr(&o)
    };
    let e = stability(&dir.path().join("out/EX-CAP-01.residuals.csv"));
    assert!(
        e.contains("residuals table") && e.contains(".fit.json"),
        "{e}"
    );
    let e = stability(&root().join("report/groups.json"));
    assert!(
        e.contains("groups table") && e.contains(".group.json"),
        "{e}"
    );
    assert!(!e.contains("invalid type"), "{e}");
    let e = stability(&root().join("ranges/campaign/capsule.campaign.toml"));
    assert!(
        e.contains("campaign file") && e.contains("rangefit campaign"),
        "{e}"
    );
    let e = stability(&dir.path().join("EX-CAP-01.toml"));
    assert!(e.contains("shot file") && e.contains("rangefit fit"), "{e}");
    let o = rangefit(dir.path(), &["report", "ranges-none.json"]);
    assert_eq!(code(&o), 2);

    // A negative count in a plan file: words, not `usize`.
    let plan = std::fs::read_to_string(root().join("ranges/examples/plan/capsule.plan.toml"))
        .unwrap()
        .replace("count = 2", "count = -2");
    std::fs::write(dir.path().join("p.plan.toml"), plan).unwrap();
    let o = rangefit(dir.path(), &["plan", "p.plan.toml", "--out", "plan"]);
    let e = stderr(&o);
    assert_eq!(code(&o), 2, "{e}");
    assert!(
        e.contains("p.plan.toml") && e.contains("whole number"),
        "{e}"
    );
    assert!(!e.contains("usize"), "{e}");

    // `--monte-carlo -5`: a count in words, not clap's `-- -5` tip.
    let o = rangefit(
        dir.path(),
        &[
            "fit",
            "EX-CAP-01.toml",
            "--monte-carlo",
            "-5",
            "--out",
            "out",
        ],
    );
    let e = stderr(&o);
    assert_eq!(code(&o), 2, "{e}");
    assert!(
        e.contains("--monte-carlo") && e.contains("whole number"),
        "{e}"
    );
    assert!(!e.contains("-- -5"), "{e}");

    // `-q` still prints the flags of a poor fit (the 4-term default model on this capsule gives a
    // χ²_ν far above 1) on standard error, and the status in words.
    let o = rangefit(dir.path(), &["fit", "EX-CAP-01.toml", "-q", "--out", "q"]);
    let (out, e) = (stdout(&o), stderr(&o));
    assert!(e.contains("warning: EX-CAP-01: [chi2]"), "{e}");
    assert!(out.starts_with("EX-CAP-01: converged, "), "{out}");
    assert_eq!(out.lines().count(), 1, "quiet: the status line only: {out}");
    assert!(fit.is_file());

    // The example prints σ's as numbers, not `Some(…)`.
    let ex = Command::new(env!("CARGO"))
        .args([
            "run",
            "--release",
            "--quiet",
            "--example",
            "fit_reference",
            "--",
        ])
        .arg(root().join("ranges/examples/EX-HFF-01.toml"))
        .current_dir(root())
        .output()
        .unwrap();
    let out = stdout(&ex);
    assert!(ex.status.success(), "{}", stderr(&ex));
    assert!(out.contains(" ± ") && !out.contains("Some("), "{out}");
}

/// Item 5: a group naming a shot no shot file has stops the campaign before the first fit (exit
/// 2, naming the file and the field), and nothing is written.
#[test]
fn an_unknown_group_member_stops_the_campaign_before_fitting() {
    let dir = tempfile::tempdir().unwrap();
    let shots = dir.path().join("shots");
    std::fs::create_dir_all(&shots).unwrap();
    for id in ["C-01", "C-02"] {
        for ext in ["toml", "csv"] {
            std::fs::copy(
                root().join(format!("ranges/campaign/shots/{id}.{ext}")),
                shots.join(format!("{id}.{ext}")),
            )
            .unwrap();
        }
    }
    std::fs::copy(
        root().join("ranges/campaign/fit.toml"),
        dir.path().join("fit.toml"),
    )
    .unwrap();
    std::fs::write(
        dir.path().join("c.campaign.toml"),
        "name = \"typo\"\nshots = [\"shots/*.toml\"]\nconfig = \"fit.toml\"\n\
         [[group]]\nname = \"pair\"\nshots = [\"C-01\", \"C-20\"]\n",
    )
    .unwrap();
    let t = std::time::Instant::now();
    let o = rangefit(dir.path(), &["campaign", "c.campaign.toml", "--out", "out"]);
    let e = stderr(&o);
    assert_eq!(code(&o), 2, "{e}");
    assert!(
        e.contains("c.campaign.toml") && e.contains("group[0].shots") && e.contains("'C-20'"),
        "{e}"
    );
    assert!(!dir.path().join("out/summary.csv").exists(), "no fit ran");
    assert!(!dir.path().join("out/C-01.fit.json").exists(), "no fit ran");
    // Loading two shots takes milliseconds; fitting them would take a tenth of a second or more.
    assert!(t.elapsed().as_secs_f64() < 5.0);
}

/// Item 6: the facilities of `ranges/` are compiled into the binary, found by name from any
/// folder, after the shot's folder and `RANGEFIT_RANGES` — never through the source tree the
/// binary was built from.
#[test]
fn bundled_facilities_are_found_without_the_source_tree() {
    let dir = tempfile::tempdir().unwrap();
    copy_example(dir.path());
    let o = rangefit(dir.path(), &["check", "EX-CAP-01.toml"]);
    let out = stdout(&o);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert!(out.contains("(bundled) arf-207m.toml"), "{out}");
    assert!(!out.contains(root().to_str().unwrap()), "{out}");

    // A facility file beside the shot wins over the bundled one of the same name.
    let mut own = std::fs::read_to_string(root().join("ranges/arf-207m.toml")).unwrap();
    own.push_str("\n# a local copy\n");
    std::fs::write(dir.path().join("arf-207m.toml"), own).unwrap();
    let o = rangefit(dir.path(), &["check", "EX-CAP-01.toml"]);
    assert!(stdout(&o).contains("(./arf-207m.toml)"), "{}", stdout(&o));

    // An unknown name lists the folders searched and the bundled names.
    let shot = std::fs::read_to_string(dir.path().join("EX-CAP-01.toml"))
        .unwrap()
        .replace("facility = \"arf-207m\"", "facility = \"arf-999m\"");
    std::fs::write(dir.path().join("EX-CAP-01.toml"), shot).unwrap();
    let o = rangefit(dir.path(), &["check", "EX-CAP-01.toml"]);
    let e = stderr(&o);
    assert!(
        e.contains("arf-999m") && e.contains("bundled with rangefit: arf-207m"),
        "{e}"
    );
    assert!(!e.contains(root().to_str().unwrap()), "{e}");
}
