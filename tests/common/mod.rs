//! Helpers shared by the integration tests: each test file that needs them says `mod common;`.
//! (Each test binary uses only some of them, hence `dead_code` is allowed here.)
#![allow(dead_code)]

pub mod cli;
pub mod corpus;
pub mod spinner;
pub mod truth;

use rangefit::simulate::synth::{load_spec, resolve_facility, simulate_shot, SimulationSpec};
use rangefit::simulate::write::{write_shot, Written};
use std::path::{Path, PathBuf};

/// The seed every property test draws its cases from, so that a run is the same on every machine
/// (a random seed made the suite's outcome depend on the run).
pub const PROPTEST_SEED: u64 = 18;

/// A property test's configuration: `cases` cases from [`PROPTEST_SEED`].
pub fn proptest_config(cases: u32) -> proptest::test_runner::Config {
    proptest::test_runner::Config {
        cases,
        rng_seed: proptest::test_runner::RngSeed::Fixed(PROPTEST_SEED),
        ..proptest::test_runner::Config::default()
    }
}

/// The crate root (where `Cargo.toml`, `ranges/` and `tests/data/` are).
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The reference shots and their facility files.
pub fn reference_dir() -> PathBuf {
    root().join("tests/data/reference")
}

/// Load a spec file, simulate it through its facility and write the shot files into `out`.
pub fn simulate_spec_file(spec_path: &Path, out: &Path) -> Written {
    let spec = load_spec(spec_path).unwrap();
    let facility = resolve_facility(&spec).unwrap();
    let shot = simulate_shot(&spec, &facility).unwrap();
    write_shot(&shot, &spec, &facility, out).unwrap()
}

/// The text of a fit configuration freeing exactly the spec's terms (their keys only, never their
/// values): `mach_ref` and a `[terms]` table; more tables may be appended.
pub fn terms_config_text(spec: &SimulationSpec) -> String {
    use rangefit::physics::aero::exponent_key;
    let mut text = format!("mach_ref = {}\n[terms]\n", spec.mach_ref);
    for (coef, list) in &spec.aero {
        let keys: Vec<String> = list
            .iter()
            .map(|[_, a, m]| format!("\"{}\"", exponent_key(*a as u32, *m as u32)))
            .collect();
        text.push_str(&format!("{coef} = [{}]\n", keys.join(", ")));
    }
    text
}

/// The lines of a fit configuration's `[initial]` table (without its header) holding every state
/// value of `s` (`x_m = …` … `r_rad_s = …`).
pub fn initial_state_lines(s: &rangefit::simulate::spec::InitialStateFile) -> String {
    let mut text = String::new();
    for (name, v) in [
        ("x_m", s.x_m),
        ("y_m", s.y_m),
        ("z_m", s.z_m),
        ("vx_m_s", s.vx_m_s),
        ("vy_m_s", s.vy_m_s),
        ("vz_m_s", s.vz_m_s),
        ("roll_deg", s.roll_deg),
        ("pitch_deg", s.pitch_deg),
        ("yaw_deg", s.yaw_deg),
        ("p_rad_s", s.p_rad_s),
        ("q_rad_s", s.q_rad_s),
        ("r_rad_s", s.r_rad_s),
    ] {
        text.push_str(&format!("{name} = {v:e}\n"));
    }
    text
}

/// Assert that `msg` contains every one of `parts`.
#[track_caller]
pub fn assert_has(msg: &str, parts: &[&str]) {
    for p in parts {
        assert!(msg.contains(p), "message {msg:?} lacks {p:?}");
    }
}

/// The median of the finite values (NaN when there are none).
pub fn median(v: &[f64]) -> f64 {
    let mut v: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}
