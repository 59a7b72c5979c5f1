//! The committed artefacts are what the commands write today: `report/` is the README's main job
//! run again, and the bundled shots (`ranges/examples/`, `ranges/campaign/shots/`,
//! `ranges/repeatability/shots/`) are their specs simulated again. A change that moves any number
//! in them fails here until they are regenerated and committed with it.
//!
//! Machine- and time-dependent, and so left out of the comparison: `timing.json`, every
//! `elapsed_s` field of the JSON files, and the date in the PDF (`YYYY-MM-DD hh:mm:ss UTC`). The
//! PDF is compared as its text (pdftotext, poppler-utils): the PDF writer names and orders its font
//! subsets differently from run to run, so its bytes are not reproducible, while its figures are
//! the PNGs' drawing code and the PNGs are compared byte for byte.

mod common;
use common::root;

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The files of a folder (names, sorted), not its subfolders.
fn files_of(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .filter_map(Result::ok)
        .filter(|e| e.path().is_file())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// A JSON value without its `elapsed_s` fields (the wall time of a fit), at any depth.
fn without_elapsed(v: Value) -> Value {
    match v {
        Value::Object(m) => Value::Object(
            m.into_iter()
                .filter(|(k, _)| k != "elapsed_s")
                .map(|(k, v)| (k, without_elapsed(v)))
                .collect(),
        ),
        Value::Array(a) => Value::Array(a.into_iter().map(without_elapsed).collect()),
        other => other,
    }
}

/// The text of a PDF with its dates masked.
fn pdf_text(path: &Path) -> String {
    let out = Command::new("pdftotext")
        .args(["-layout"])
        .arg(path)
        .arg("-")
        .output()
        .expect("pdftotext (poppler-utils: apt-get install -y poppler-utils) reads the PDF");
    assert!(out.status.success(), "pdftotext {}", path.display());
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    // `2026-12-17 12:06:27 UTC` → `DATE UTC`, without a regex crate.
    let mut masked = String::with_capacity(text.len());
    let b = text.as_bytes();
    let mut i = 0;
    while i < b.len() {
        let is_date = b.len() >= i + 19
            && b[i..i + 19].iter().enumerate().all(|(k, c)| match k {
                4 | 7 => *c == b'-',
                10 => *c == b' ',
                13 | 16 => *c == b':',
                _ => c.is_ascii_digit(),
            });
        if is_date {
            masked.push_str("DATE");
            i += 19;
        } else {
            let ch = text[i..].chars().next().unwrap();
            masked.push(ch);
            i += ch.len_utf8();
        }
    }
    mask_fit_time(&masked)
}

/// A shot report's `(fit time 0.09 s)` (wall time, like `elapsed_s`) → `(fit time T s)`; the
/// number may follow a line break of the layout.
fn mask_fit_time(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(k) = rest.find("fit time") {
        let (head, tail) = rest.split_at(k + "fit time".len());
        out.push_str(head);
        let ws = tail.len() - tail.trim_start().len();
        let num = tail[ws..]
            .find(|c: char| !(c.is_ascii_digit() || c == '.'))
            .unwrap_or(tail.len() - ws);
        out.push_str(&tail[..ws]);
        if num > 0 {
            out.push('T');
        }
        rest = &tail[ws + num..];
    }
    out.push_str(rest);
    out
}

/// The first line where two texts differ, for the message.
fn first_difference(a: &str, b: &str) -> String {
    for (k, (x, y)) in a.lines().zip(b.lines()).enumerate() {
        if x != y {
            return format!("line {}:\n  committed:   {x}\n  regenerated: {y}", k + 1);
        }
    }
    format!(
        "one is longer ({} vs {} lines)",
        a.lines().count(),
        b.lines().count()
    )
}

/// Whether `committed` and `regenerated` hold the same artefact, up to the machine-dependent
/// parts; `Err` says where they differ.
fn same_artefact(committed: &Path, regenerated: &Path) -> Result<(), String> {
    let name = committed
        .file_name()
        .unwrap()
        .to_string_lossy()
        .into_owned();
    let read = |p: &Path| std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    if name.ends_with(".json") {
        let parse = |p: &Path| -> String {
            let v: Value = serde_json::from_slice(&read(p)).unwrap();
            serde_json::to_string_pretty(&without_elapsed(v)).unwrap()
        };
        let (a, b) = (parse(committed), parse(regenerated));
        return if a == b {
            Ok(())
        } else {
            Err(first_difference(&a, &b))
        };
    }
    if name.ends_with(".pdf") {
        let (a, b) = (pdf_text(committed), pdf_text(regenerated));
        return if a == b {
            Ok(())
        } else {
            Err(first_difference(&a, &b))
        };
    }
    let (a, b) = (read(committed), read(regenerated));
    if a == b {
        Ok(())
    } else if let (Ok(x), Ok(y)) = (std::str::from_utf8(&a), std::str::from_utf8(&b)) {
        Err(first_difference(x, y))
    } else {
        Err(format!("{} vs {} bytes", a.len(), b.len()))
    }
}

/// Compare every file of `committed` (except `skip`) with its namesake in `regenerated`; the
/// message lists every difference and how to regenerate.
fn assert_same_folder(committed: &Path, regenerated: &Path, skip: &[&str], how: &str) {
    let (a, b) = (files_of(committed), files_of(regenerated));
    let a: Vec<&String> = a.iter().filter(|f| !skip.contains(&f.as_str())).collect();
    let b: Vec<&String> = b.iter().filter(|f| !skip.contains(&f.as_str())).collect();
    assert_eq!(a, b, "the same files in {}", committed.display());
    let mut differ = Vec::new();
    for f in a {
        if let Err(e) = same_artefact(&committed.join(f), &regenerated.join(f)) {
            differ.push(format!("{f}: {e}"));
        }
    }
    assert!(
        differ.is_empty(),
        "{} of the committed files in {} are not what the command writes now ({how}):\n{}",
        differ.len(),
        committed.display(),
        differ.join("\n")
    );
}

fn rangefit(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_rangefit"))
        .args(args)
        .current_dir(root())
        .env_remove("RANGEFIT_RANGES")
        .output()
        .expect("the binary runs")
}

/// Run `rangefit campaign FILE --out DIR/out` (it must succeed) and return the output folder.
fn campaign_into(file: &str, dir: &Path) -> PathBuf {
    let out = dir.join("out");
    let o = rangefit(&["campaign", file, "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    out
}

/// `report/` is the README's main job, run again.
#[test]
fn committed_report_is_what_the_main_command_writes() {
    let dir = tempfile::tempdir().unwrap();
    let out = campaign_into("ranges/campaign/capsule.campaign.toml", dir.path());
    assert_same_folder(
        &root().join("report"),
        &out,
        &["timing.json"],
        "cargo run --release -- campaign ranges/campaign/capsule.campaign.toml --out report/",
    );
}

/// Simulate every spec of `specs` into a temporary folder and compare with `shots`.
fn assert_specs_reproduce(specs: &Path, shots: &Path, how: &str) {
    let dir = tempfile::tempdir().unwrap();
    let mut n = 0;
    for spec in files_of(specs).iter().filter(|f| f.ends_with(".toml")) {
        let path: PathBuf = specs.join(spec);
        let o = rangefit(&[
            "simulate",
            path.to_str().unwrap(),
            "--out",
            dir.path().to_str().unwrap(),
        ]);
        assert!(
            o.status.success(),
            "{spec}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        n += 1;
    }
    assert!(n > 0, "specs in {}", specs.display());
    // (Beside the shots a folder may hold fit configurations, `*.fit.toml`, and notes.)
    let not_shots: Vec<String> = files_of(shots)
        .into_iter()
        .filter(|f| f.ends_with(".fit.toml") || f.ends_with(".md"))
        .collect();
    let skip: Vec<&str> = not_shots.iter().map(String::as_str).collect();
    assert_same_folder(shots, dir.path(), &skip, how);
}

/// The example shots are their specs simulated again.
#[test]
fn bundled_example_shots_are_what_simulate_writes() {
    assert_specs_reproduce(
        &root().join("ranges/examples/specs"),
        &root().join("ranges/examples"),
        "for s in ranges/examples/specs/*.toml; do cargo run --release -- simulate \"$s\" --out ranges/examples; done",
    );
}

/// The campaign's shots are their specs simulated again.
#[test]
fn bundled_campaign_shots_are_what_simulate_writes() {
    assert_specs_reproduce(
        &root().join("ranges/campaign/specs"),
        &root().join("ranges/campaign/shots"),
        "for s in ranges/campaign/specs/*.toml; do cargo run --release -- simulate \"$s\" --out ranges/campaign/shots; done",
    );
}

/// The repeatability campaign's shots (drawn aerodynamics, `[scatter]`) are their specs simulated
/// again.
#[test]
fn bundled_repeatability_shots_are_what_simulate_writes() {
    assert_specs_reproduce(
        &root().join("ranges/repeatability/specs"),
        &root().join("ranges/repeatability/shots"),
        "for s in ranges/repeatability/specs/*.toml; do cargo run --release -- simulate \"$s\" --out ranges/repeatability/shots; done",
    );
}

/// `report/repeatability/` is the bundled repeatability campaign's report, run again.
#[test]
fn committed_repeatability_report_is_what_its_command_writes() {
    let dir = tempfile::tempdir().unwrap();
    let out = campaign_into(
        "ranges/repeatability/repeatability.campaign.toml",
        dir.path(),
    );
    assert_same_folder(
        &root().join("report/repeatability"),
        &out,
        &["timing.json"],
        "cargo run --release -- campaign ranges/repeatability/repeatability.campaign.toml --out report/repeatability/",
    );
}

/// `uncertainty = "statistical"` gives the campaign outputs of before the shot-to-shot scatter
/// (issue 19): the database as the joint fits give it (committed from the last run before),
/// the shot summary as the default run's (it does not depend on it).
#[test]
fn statistical_uncertainty_reproduces_the_joint_fits_database() {
    let text = std::fs::read_to_string(root().join("ranges/campaign/capsule.campaign.toml"))
        .unwrap()
        .replacen(
            "config = \"fit.toml\"",
            "config = \"fit.toml\"\nuncertainty = \"statistical\"",
            1,
        );
    // Beside the bundled campaign, so that its relative paths (and the paths the results
    // record) are the same; removed on drop.
    let file = tempfile::Builder::new()
        .prefix(".statistical-")
        .suffix(".campaign.toml")
        .tempfile_in(root().join("ranges/campaign"))
        .unwrap();
    std::fs::write(file.path(), text).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let out = campaign_into(file.path().to_str().unwrap(), dir.path());
    same_artefact(
        &root().join("tests/data/capsule-campaign-statistical/database.csv"),
        &out.join("database.csv"),
    )
    .unwrap_or_else(|e| panic!("database.csv with uncertainty = \"statistical\": {e}"));
    same_artefact(&root().join("report/summary.csv"), &out.join("summary.csv"))
        .unwrap_or_else(|e| panic!("summary.csv: {e}"));
}

/// The fragment example's shot is its spec simulated again.
#[test]
fn bundled_fragment_shot_is_what_simulate_writes() {
    assert_specs_reproduce(
        &root().join("ranges/fragment/specs"),
        &root().join("ranges/fragment"),
        "cargo run --release -- simulate ranges/fragment/specs/FRAG-01.toml --out ranges/fragment",
    );
}

/// `report/fragment/` is the fragment example's fit and report, run again.
#[test]
fn committed_fragment_report_is_what_its_command_writes() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let o = rangefit(&[
        "fit",
        "ranges/fragment/FRAG-01.toml",
        "--report",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_same_folder(
        &root().join("report/fragment"),
        &out,
        &[],
        "cargo run --release -- fit ranges/fragment/FRAG-01.toml --report --out report/fragment",
    );
}

/// The fragment campaign's shots are their specs simulated again.
#[test]
fn bundled_fragment_campaign_shots_are_what_simulate_writes() {
    assert_specs_reproduce(
        &root().join("ranges/fragment/campaign/specs"),
        &root().join("ranges/fragment/campaign/shots"),
        "for s in ranges/fragment/campaign/specs/*.toml; do cargo run --release -- simulate \"$s\" --out ranges/fragment/campaign/shots; done",
    );
}

/// `report/fragment-campaign/` is the fragment campaign's report, run again.
#[test]
fn committed_fragment_campaign_report_is_what_its_command_writes() {
    let dir = tempfile::tempdir().unwrap();
    let out = campaign_into(
        "ranges/fragment/campaign/fragment.campaign.toml",
        dir.path(),
    );
    assert_same_folder(
        &root().join("report/fragment-campaign"),
        &out,
        &["timing.json"],
        "cargo run --release -- campaign ranges/fragment/campaign/fragment.campaign.toml --out report/fragment-campaign/",
    );
}
