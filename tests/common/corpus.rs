//! The shots the start is tried on: the start-robustness set of `tests/start_robustness.rs`, and
//! the corpus of the tail benchmark (`benches/corpus.rs`): the reference shots, those 40, the
//! Basic Finner series of `tests/data/basic-finner` and spinner twins of `tests/spinner.rs`, each
//! with the configuration it is fitted with.

use super::spinner::{config_for as spinner_config, spec_for as spinner_spec, twin_flight};
use super::{initial_state_lines, root, terms_config_text};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rangefit::fit::config::FitConfigFile;
use rangefit::fit::FitConfig;
use rangefit::input::{load_shot, Shot};
use rangefit::simulate::spec::InitialStateFile;
use rangefit::simulate::synth::{load_spec, resolve_facility, simulate_shot, SimulationSpec};
use rangefit::simulate::write::write_shot;
use std::path::Path;

/// Seed offset of the random initial conditions (apart from the noise seed `k`).
const ANGLE_SEED_OFFSET: u64 = 7_000;

/// A facility with its body: the example spec and the largest |q|, |r| drawn.
struct Case {
    spec_file: &'static str,
    rate_max_rad_s: f64,
}

const CASES: [Case; 3] = [
    Case {
        spec_file: "EX-CAP-01.toml",
        rate_max_rad_s: 30.0,
    },
    Case {
        spec_file: "EX-FIN-01.toml",
        rate_max_rad_s: 10.0,
    },
    Case {
        spec_file: "EX-HFF-01.toml",
        rate_max_rad_s: 200.0,
    },
];

/// Start-robustness shot `k`: facility `k mod 3` with that facility's example body, noise seed
/// `k`, random initial angles (2…8° of random sign) and rates (`tests/start_robustness.rs`).
pub fn robustness_spec(k: u64) -> SimulationSpec {
    let case = &CASES[(k % 3) as usize];
    let mut spec = load_spec(&root().join("ranges/examples/specs").join(case.spec_file)).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(ANGLE_SEED_OFFSET + k);
    let angle = |rng: &mut ChaCha8Rng| {
        let sign = if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
        sign * rng.gen_range(2.0..8.0)
    };
    spec.initial.pitch_deg = angle(&mut rng);
    spec.initial.yaw_deg = angle(&mut rng);
    spec.initial.q_rad_s = rng.gen_range(-case.rate_max_rad_s..case.rate_max_rad_s);
    spec.initial.r_rad_s = rng.gen_range(-case.rate_max_rad_s..case.rate_max_rad_s);
    spec.seed = k;
    spec.id = format!("ROB-{k:02}");
    spec
}

/// A fit configuration freeing exactly the spec's terms, with optional `[initial]` values.
pub fn robustness_config(spec: &SimulationSpec, initial: Option<&InitialStateFile>) -> FitConfig {
    let mut text = terms_config_text(spec);
    if let Some(s) = initial {
        text.push_str("[initial]\n");
        text.push_str(&initial_state_lines(s));
    }
    config_from_text(&text)
}

fn config_from_text(text: &str) -> FitConfig {
    let file: FitConfigFile = toml::from_str(text).unwrap();
    FitConfig::from_file(file, Path::new("<corpus config>")).unwrap()
}

/// One shot of the corpus with the configuration it is fitted with.
pub struct CorpusShot {
    /// Body class: `capsule`, `finner`, `hff cone`, `shell`.
    pub class: &'static str,
    /// Where it comes from, e.g. `REF-CAP-01`, `ROB-07`, `BF-05`, `SPIN-03`.
    pub id: String,
    /// The shot, loaded from the files written for it.
    pub shot: Shot,
    /// Its fit configuration.
    pub config: FitConfig,
}

/// Simulate a spec into `dir` and load the shot back.
fn simulated(spec: &SimulationSpec, dir: &Path) -> Shot {
    let facility = resolve_facility(spec).unwrap();
    let synthetic = simulate_shot(spec, &facility).unwrap();
    let written = write_shot(&synthetic, spec, &facility, dir).unwrap();
    load_shot(&written.shot).unwrap()
}

/// The body class of a start-robustness shot.
fn robustness_class(k: u64) -> &'static str {
    ["capsule", "finner", "hff cone"][(k % 3) as usize]
}

/// The corpus (shots written into `dir`): the three reference shots with their configurations,
/// the 40 start-robustness shots, the eight Basic Finner shots of `tests/data/basic-finner` fitted
/// with the spin free (`fit_roll = true`, the default four candidates: the tail of issue 23) and
/// `spinners` spinner twins (flights `k mod 8`).
pub fn corpus(dir: &Path, spinners: u64) -> Vec<CorpusShot> {
    let mut out = Vec::new();
    let reference = root().join("tests/data/reference");
    for (class, id, cfg) in [
        ("capsule", "REF-CAP-01", "ref-cap-01.fit.toml"),
        ("finner", "REF-FIN-01", "ref-fin-01.fit.toml"),
        ("shell", "REF-SHL-01", "ref-shl-01.fit.toml"),
    ] {
        out.push(CorpusShot {
            class,
            id: id.into(),
            shot: load_shot(&reference.join(format!("{id}.toml"))).unwrap(),
            config: FitConfig::load(&root().join("tests/data").join(cfg)).unwrap(),
        });
    }
    for k in 0..40 {
        let spec = robustness_spec(k);
        out.push(CorpusShot {
            class: robustness_class(k),
            id: spec.id.clone(),
            shot: simulated(&spec, dir),
            config: robustness_config(&spec, None),
        });
    }
    let bf = root().join("tests/data/basic-finner");
    let bf_config = config_from_text(
        "[terms]\nCA = [\"a0\"]\nCN = [\"a1\"]\nCm = [\"a1\"]\nCmqs = [\"a0\"]\n[settings]\nfit_roll = true\n",
    );
    for k in 1..=8 {
        let spec = load_spec(&bf.join(format!("specs/BF-{k:02}.toml"))).unwrap();
        out.push(CorpusShot {
            class: "finner",
            id: spec.id.clone(),
            shot: simulated(&spec, dir),
            config: bf_config.clone(),
        });
    }
    for k in 0..spinners {
        let f = twin_flight(k);
        let spec = spinner_spec(&f, &format!("SPIN-{k:02}"), 900 + k);
        out.push(CorpusShot {
            class: "shell",
            id: spec.id.clone(),
            shot: simulated(&spec, dir),
            config: spinner_config(&spec, f.roll, None),
        });
    }
    out
}
