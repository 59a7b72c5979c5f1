//! The start candidates race (issue 23): a later candidate far behind the best one gives up, and its
//! trajectories get a step budget from the best one's — without changing the winner or the minimum.
//! The shot is the Basic Finner BF-05 of `tests/data/basic-finner` fitted with the spin free (its
//! three losing candidates crawled at 17–55× the winner's χ² for their full eight iterations).

mod common;
use common::root;

use rangefit::fit::config::FitConfigFile;
use rangefit::fit::{fit_shot, FitConfig};
use rangefit::input::load_shot;
use rangefit::simulate::synth::{load_spec, resolve_facility, simulate_shot};
use rangefit::simulate::write::write_shot;
use std::path::Path;

#[test]
fn raced_start_keeps_the_winner_and_the_minimum_at_a_fraction_of_the_iterations() {
    let spec = load_spec(&root().join("tests/data/basic-finner/specs/BF-05.toml")).unwrap();
    let facility = resolve_facility(&spec).unwrap();
    let synthetic = simulate_shot(&spec, &facility).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let written = write_shot(&synthetic, &spec, &facility, dir.path()).unwrap();
    let shot = load_shot(&written.shot).unwrap();
    let text = "[terms]\nCA = [\"a0\"]\nCN = [\"a1\"]\nCm = [\"a1\"]\nCmqs = [\"a0\"]\n[settings]\nfit_roll = true\n";
    let file: FitConfigFile = toml::from_str(text).unwrap();
    let raced_config = FitConfig::from_file(file, Path::new("<race>")).unwrap();
    assert!(raced_config.settings.race_starts, "racing is the default");
    let mut full_config = raced_config.clone();
    full_config.settings.race_starts = false;

    let raced = fit_shot(&shot, &raced_config).unwrap();
    let full = fit_shot(&shot, &full_config).unwrap();
    assert!(raced.status.is_success() && full.status.is_success());
    assert_eq!(raced.start.winner, full.start.winner);
    // The same minimum: the winner's run is not touched by the race.
    assert_eq!(raced.chi2, full.chi2);
    let abandoned = raced
        .start
        .candidates
        .iter()
        .filter(|c| c.label.contains("abandoned after"))
        .count();
    assert!(abandoned >= 2, "{:#?}", raced.start.candidates);
    assert!(
        !full
            .start
            .candidates
            .iter()
            .any(|c| c.label.contains("abandoned")),
        "without the race no candidate gives up"
    );
    // Deterministic cost, not wall time: the losers' iterations are cut, the winner's path
    // (the fit's own iterations) is the same.
    let spent = |fit: &rangefit::fit::FitResult| -> usize {
        let stage1: usize = fit
            .start
            .candidates
            .iter()
            .filter_map(|c| c.iterations)
            .sum();
        stage1 + fit.iterations
    };
    assert_eq!(raced.iterations, full.iterations);
    assert!(
        spent(&raced) * 3 / 2 <= spent(&full),
        "raced {} vs full {} iterations over the candidates and the fit",
        spent(&raced),
        spent(&full)
    );
}
