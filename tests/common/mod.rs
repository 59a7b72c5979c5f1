//! Helpers shared by the integration tests: each test file that needs them says `mod common;`.
//! (Each test binary uses only some of them, hence `dead_code` is allowed here.)
#![allow(dead_code)]

use rangefit::simulate::synth::{
    load_spec, resolve_facility, simulate_shot, write_shot, SimulationSpec, Written,
};
use std::path::{Path, PathBuf};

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
