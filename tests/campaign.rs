//! Campaigns: parallel single fits, multiple fits through the campaign, a corrupt shot that does not
//! stop the others, results independent of the number of jobs, and the campaign file's errors.
//!
//! The shots are simulated here from the bundled campaign's specs (`ranges/campaign/specs/`) into a
//! temporary folder, so the tests do not depend on the committed shot files.

mod common;
use common::{root, simulate_spec_file};

use rangefit::campaign::{run_campaign, Campaign, Outcome, RunOptions, Silent};
use std::path::{Path, PathBuf};
use std::process::Command;

/// Truth must lie within this many reported σ (the campaign issue's acceptance).
const Z_MAX: f64 = 3.0;
/// `Cmqs.a2` of the bundled capsule's truth (specs C-01 … C-12).
const TRUE_CMQS_A2: f64 = -8.0;

/// Simulate the bundled specs `ids` into `dir/shots` and copy the campaign's fit configuration to
/// `dir/fit.toml`.
fn make_shots(dir: &Path, ids: &[&str]) {
    for id in ids {
        simulate_spec_file(
            &root().join(format!("ranges/campaign/specs/{id}.toml")),
            &dir.join("shots"),
        );
    }
    std::fs::copy(
        root().join("ranges/campaign/fit.toml"),
        dir.join("fit.toml"),
    )
    .unwrap();
}

fn write_campaign(dir: &Path, body: &str) -> PathBuf {
    let p = dir.join("test.campaign.toml");
    std::fs::write(&p, body).unwrap();
    p
}

/// The multiple fit of a campaign group recovers the nonlinear damping term within 3σ of the
/// truth, with a smaller σ than any single shot of the group.
#[test]
fn campaign_group_pins_nonlinear_damping() {
    let dir = tempfile::tempdir().unwrap();
    // Three amplitudes near Mach 2 (initial pitch 8°, 10°, 7°).
    make_shots(dir.path(), &["C-02", "C-04", "C-06"]);
    let path = write_campaign(
        dir.path(),
        r#"
name = "damping"
shots = ["shots/*.toml"]
config = "fit.toml"
[[group]]
name = "all three"
shots = ["C-02", "C-04", "C-06"]
"#,
    );
    let c = Campaign::load(&path).unwrap();
    let run = run_campaign(&c, RunOptions { jobs: 2 }, &Silent).unwrap();
    assert!(run.all_succeeded(), "{:?}", run.failures());
    let g = run.groups[0].converged_fit().expect("the group converged");
    let t = g.term_estimate("Cmqs.a2").unwrap();
    let s = t.sigma.unwrap();
    let z = (t.value - TRUE_CMQS_A2) / s;
    let singles: Vec<f64> = run
        .shots
        .iter()
        .map(|r| {
            r.converged_fit()
                .unwrap()
                .term("Cmqs.a2")
                .unwrap()
                .sigma
                .unwrap()
        })
        .collect();
    println!(
        "group Cmqs.a2 = {:.3} ± {s:.3} (z = {z:+.2}); single σ {singles:?}",
        t.value
    );
    assert!(z.abs() < Z_MAX, "z = {z}");
    for (r, si) in run.shots.iter().zip(&singles) {
        assert!(s < *si, "group σ {s} not below {}'s σ {si}", r.id());
    }
}

fn run_cli(campaign: &Path, out: &Path, jobs: usize) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_rangefit"))
        .arg("campaign")
        .arg(campaign)
        .arg("--out")
        .arg(out)
        .arg("--jobs")
        .arg(jobs.to_string())
        .env("SOURCE_DATE_EPOCH", "1700000000")
        .output()
        .unwrap()
}

/// A shot with a garbage row fails with its file and line; the others are fitted and written; the
/// exit status says that not all succeeded.
#[test]
fn corrupt_shot_is_reported_and_the_others_go_on() {
    let dir = tempfile::tempdir().unwrap();
    make_shots(dir.path(), &["C-03", "C-07", "C-11"]);
    let csv = dir.path().join("shots/C-07.csv");
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    // Line 6 of the file (header = line 1) becomes garbage.
    lines[5] = "S05,0.0123,garbage,!!,,".into();
    std::fs::write(&csv, lines.join("\n") + "\n").unwrap();
    let path = write_campaign(
        dir.path(),
        r#"
name = "one bad shot"
shots = ["shots/*.toml"]
config = "fit.toml"
"#,
    );
    let out = dir.path().join("out");
    let o = run_cli(&path, &out, 2);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "stderr: {stderr}");
    assert!(
        stderr.contains("C-07.csv: line 6"),
        "the bad shot is not reported by file and line: {stderr}"
    );
    for id in ["C-03", "C-11"] {
        assert!(
            out.join(format!("{id}.fit.json")).is_file(),
            "{id} not written"
        );
    }
    assert!(!out.join("C-07.fit.json").exists());
    let summary = std::fs::read_to_string(out.join("summary.csv")).unwrap();
    let bad = summary.lines().find(|l| l.starts_with("C-07,")).unwrap();
    assert!(
        bad.contains("invalid_input") && bad.contains("line 6"),
        "{bad}"
    );
    assert_eq!(
        summary
            .lines()
            .filter(|l| l.contains(",converged,"))
            .count(),
        2
    );
    assert!(out.join("campaign-report.pdf").is_file());
}

/// `--jobs 1` and `--jobs 2` write byte-identical summaries (shots, groups, database) and figures.
#[test]
fn summaries_do_not_depend_on_the_number_of_jobs() {
    let dir = tempfile::tempdir().unwrap();
    make_shots(dir.path(), &["C-05", "C-06", "C-08", "C-09"]);
    let path = write_campaign(
        dir.path(),
        r#"
name = "jobs"
shots = ["shots/C-0[5-9].toml"]
config = "fit.toml"
[[group_rule]]
mach_bin_width = 0.5
"#,
    );
    let (a, b) = (dir.path().join("j1"), dir.path().join("j2"));
    let o1 = run_cli(&path, &a, 1);
    let o2 = run_cli(&path, &b, 2);
    assert_eq!(
        o1.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o1.stderr)
    );
    assert_eq!(
        o2.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o2.stderr)
    );
    for f in [
        "summary.csv",
        "summary.json",
        "groups.csv",
        "database.csv",
        "campaign-coefficients.png",
        "campaign-amplitude.png",
    ] {
        let x = std::fs::read(a.join(f)).unwrap();
        let y = std::fs::read(b.join(f)).unwrap();
        assert!(x == y, "{f} differs between --jobs 1 and --jobs 2");
    }
    // Mean Mach of C-05, C-06 is in [2, 2.5), of C-08, C-09 in [2.5, 3): two bin groups.
    let groups = std::fs::read_to_string(a.join("groups.csv")).unwrap();
    assert!(
        groups.contains("M2.0\u{2013}2.5,C-05;C-06,converged"),
        "{groups}"
    );
    assert!(
        groups.contains("M2.5\u{2013}3.0,C-08;C-09,converged"),
        "{groups}"
    );
    for f in [
        "campaign-coefficients.png",
        "campaign-amplitude.png",
        "M2.0-2.5.group.json",
    ] {
        assert!(a.join(f).is_file(), "{f} not written");
    }
    let timing: serde_json::Value =
        serde_json::from_slice(&std::fs::read(b.join("timing.json")).unwrap()).unwrap();
    assert_eq!(timing["jobs"], 2);
}

/// Errors of the campaign file name the file and the field.
#[test]
fn campaign_file_errors_name_file_and_field() {
    let dir = tempfile::tempdir().unwrap();
    let p = write_campaign(dir.path(), "name = \"x\"\nshots = [\"nothing/*.toml\"]\n");
    let e = Campaign::load(&p).unwrap_err().to_string();
    assert!(
        e.contains("test.campaign.toml") && e.contains("shots[0]") && e.contains("matches no file"),
        "{e}"
    );
    let p = write_campaign(
        dir.path(),
        "name = \"x\"\nshots = [\"a.toml\"]\n[[group]]\nname = \"g\"\nshots = [\"A\"]\n",
    );
    let e = Campaign::load(&p).unwrap_err().to_string();
    assert!(
        e.contains("group[0].shots") && e.contains("at least 2"),
        "{e}"
    );
    let p = write_campaign(
        dir.path(),
        "name = \"x\"\nshots = [\"a.toml\"]\nbogus = 1\n",
    );
    let e = Campaign::load(&p).unwrap_err().to_string();
    assert!(e.contains("line 3") && e.contains("bogus"), "{e}");
    let p = write_campaign(
        dir.path(),
        "name = \"x\"\nshots = [\"a.toml\"]\n[[group_rule]]\nmach_bin_width = 0\n",
    );
    let e = Campaign::load(&p).unwrap_err().to_string();
    assert!(e.contains("group_rule[0].mach_bin_width"), "{e}");
}

/// An explicit group with a member that did not converge or is unknown is skipped and reported,
/// and a missing plain shot file is a failure of that shot only.
#[test]
fn groups_with_missing_members_are_skipped() {
    let dir = tempfile::tempdir().unwrap();
    make_shots(dir.path(), &["C-01", "C-05"]);
    let path = write_campaign(
        dir.path(),
        r#"
name = "skips"
shots = ["shots/*.toml", "shots/NOPE.toml"]
config = "fit.toml"
[[group]]
name = "with a stranger"
shots = ["C-01", "X-99"]
"#,
    );
    let c = Campaign::load(&path).unwrap();
    let run = run_campaign(&c, RunOptions { jobs: 1 }, &Silent).unwrap();
    assert!(!run.all_succeeded());
    let missing = run
        .shots
        .iter()
        .find(|s| s.file.ends_with("NOPE.toml"))
        .unwrap();
    assert_eq!(missing.outcome, Outcome::InvalidInput);
    assert!(missing.message.contains("NOPE.toml"), "{}", missing.message);
    assert_eq!(run.groups[0].outcome, Outcome::Skipped);
    assert!(
        run.groups[0].message.contains("X-99"),
        "{}",
        run.groups[0].message
    );
    assert_eq!(
        run.shots
            .iter()
            .filter(|s| s.outcome == Outcome::Converged)
            .count(),
        2
    );
}

/// `whiteness = true` gives every single fit the whiteness test and the colour-corrected σ's, as
/// `rangefit fit` does; without it (the default) the campaign skips them.
#[test]
fn campaign_whiteness_is_opt_in() {
    let dir = tempfile::tempdir().unwrap();
    make_shots(dir.path(), &["C-01", "C-03"]);
    for (on, key) in [(true, "whiteness = true\n"), (false, "")] {
        let path = write_campaign(
            dir.path(),
            &format!("name = \"w\"\nshots = [\"shots/*.toml\"]\nconfig = \"fit.toml\"\n{key}"),
        );
        let c = Campaign::load(&path).unwrap();
        let run = run_campaign(&c, RunOptions { jobs: 2 }, &Silent).unwrap();
        assert!(run.all_succeeded(), "{:?}", run.failures());
        for r in &run.shots {
            let f = r.converged_fit().unwrap();
            assert_eq!(f.whiteness.is_some(), on, "{}: whiteness {on}", f.shot);
            assert_eq!(
                f.coefficients.iter().all(|c| c.sigma_colored.is_some()),
                on,
                "{}",
                f.shot
            );
        }
    }
}

/// `--quiet` as in `fit`: a status line per shot and the verdict on standard output, no opening
/// line on standard error, no list of the files (which are all written).
#[test]
fn quiet_prints_a_line_per_shot_and_the_verdict() {
    let dir = tempfile::tempdir().unwrap();
    make_shots(dir.path(), &["C-03"]);
    let path = write_campaign(
        dir.path(),
        r#"
name = "quiet"
shots = ["shots/*.toml"]
config = "fit.toml"
"#,
    );
    let out = dir.path().join("out");
    let o = Command::new(env!("CARGO_BIN_EXE_rangefit"))
        .args([
            "campaign",
            path.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "-q",
        ])
        .output()
        .unwrap();
    let (stdout, stderr) = (
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr),
    );
    assert_eq!(o.status.code(), Some(0), "{stderr}");
    let lines: Vec<&str> = stdout.lines().collect();
    assert_eq!(lines.len(), 2, "{stdout}");
    assert!(
        lines[0].starts_with("C-03") && lines[0].contains("converged"),
        "{stdout}"
    );
    assert!(lines[1].starts_with("all 1 shots"), "{stdout}");
    assert!(!stderr.contains("campaign 'quiet'"), "{stderr}");
    assert!(out.join("C-03.fit.json").is_file() && out.join("campaign-report.pdf").is_file());
}
