//! Running the `rangefit` binary as a user would, for the command-line tests (`tests/cli.rs`,
//! `tests/newcomer.rs`): in a folder of the test's, without `RANGEFIT_RANGES` from the caller's
//! environment.

use super::root;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Run `rangefit ARGS…` with `dir` as the working directory.
pub fn rangefit(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_rangefit"))
        .args(args)
        .current_dir(dir)
        .env_remove("RANGEFIT_RANGES")
        .output()
        .expect("the binary runs")
}

pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

pub fn code(o: &Output) -> i32 {
    o.status.code().expect("exited, not killed")
}

/// Copy the example shot EX-CAP-01 (toml + csv) into `dir`; the facility is found by name in the
/// project's `ranges/`.
pub fn copy_example(dir: &Path) -> PathBuf {
    let src = root().join("ranges/examples");
    for f in ["EX-CAP-01.toml", "EX-CAP-01.csv"] {
        std::fs::copy(src.join(f), dir.join(f)).unwrap();
    }
    dir.join("EX-CAP-01.toml")
}

/// The model of the example capsule's truth, free (the reference capsule's fit configuration).
pub fn capsule_config() -> String {
    root()
        .join("tests/data/ref-cap-01.fit.toml")
        .display()
        .to_string()
}
