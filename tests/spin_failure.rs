//! Sensible failure: a spinner fitted with a wrong, held spin cannot describe its data. The fit
//! must end early — at a (poor) minimum of the wrong model, flagged by its χ²_ν, or stopped with a
//! status that says why and names the start it came from — never by running out its iteration
//! budget. (The wrong model's best minimum found so far is χ²_ν 1.71: a statically stable C_mα of
//! the opposite sign whose slow arm mimics the measured one; earlier solver paths ended at a
//! minimum of χ²_ν 47.7. Either is beyond the χ² band of the noise and flagged.)

use rangefit::fit::config::FitConfigFile;
use rangefit::fit::{fit_shot, FitConfig, FitStatus, FlagKind};
use rangefit::input::load_shot;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Iterations a hopeless fit may use in all (stage-1 candidates, continuation, final stage):
/// well below the default budget (8 per candidate + 2 × 100), so the stop is the no-progress test.
const EARLY_STOP_ITERATIONS: usize = 80;

#[test]
fn wrong_spin_ends_early_and_says_why() {
    let shot = load_shot(&root().join("tests/data/reference/REF-SHL-01.toml")).unwrap();
    // The spin held at the truth's magnitude but the wrong sense: the arms turn the wrong way and
    // the model cannot follow the measured motion.
    let text = r#"
mach_ref = 2.45
[terms]
CA = ["a0", "a2"]
CN = ["a1"]
Cm = ["a1"]
Cmqs = ["a0"]
Cnp = ["a1"]
[fixed]
"Clp.a0" = -0.015
[initial]
p_rad_s = -10783.0
"#;
    let file: FitConfigFile = toml::from_str(text).unwrap();
    let config = FitConfig::from_file(file, Path::new("<wrong spin>")).unwrap();
    let fit = fit_shot(&shot, &config).unwrap();
    println!(
        "status {:?}, {} iterations, χ²_ν = {:.2}, {:.3} s: {}",
        fit.status, fit.iterations, fit.reduced_chi2, fit.elapsed_s, fit.message
    );
    assert!(
        fit.iterations < EARLY_STOP_ITERATIONS,
        "{} iterations: {}",
        fit.iterations,
        fit.message
    );
    match fit.status {
        // A minimum of the wrong model: converged, and flagged by its χ²_ν (beyond the band of the
        // noise; "does not describe the data" beyond χ²_ν 3).
        FitStatus::Converged => assert!(
            fit.flags.iter().any(|f| f.kind == FlagKind::Chi2
                && (f.message.contains("the model does not describe the data")
                    || f.message
                        .contains("the stated σ's or the model do not match the data"))),
            "χ²_ν {}: {:?}",
            fit.reduced_chi2,
            fit.flags
        ),
        _ => {
            assert!(fit.message.contains("start candidate"), "{}", fit.message);
            assert!(fit.flags.iter().any(|f| f.kind == FlagKind::NotConverged));
        }
    }
}

#[test]
fn time_limit_is_a_status() {
    let shot = load_shot(&root().join("tests/data/reference/REF-SHL-01.toml")).unwrap();
    let mut config = FitConfig::load(&root().join("tests/data/ref-shl-01.fit.toml")).unwrap();
    config.settings.time_limit_s = 1e-3;
    let fit = fit_shot(&shot, &config).unwrap();
    println!("status {:?}: {}", fit.status, fit.message);
    assert_eq!(fit.status, FitStatus::TimeLimit, "{}", fit.message);
    assert!(fit.message.contains("time limit"), "{}", fit.message);
}
