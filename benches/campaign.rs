//! Campaign benchmarks (a scripted benchmark, `harness = false`): `cargo bench --bench campaign`.
//!
//! 1. **Parallel speed-up**: a 12-shot campaign (the bundled specs C-01 … C-12, simulated into a
//!    temporary folder) fitted with `jobs = 1` and `jobs = 2`; best of `REPEATS` wall times each,
//!    and the speed-up (target ≥ 1.6× on two cores). The summaries of both runs are compared too.
//! 2. **Group-fit cost against the number of shots** (2, 4, 8): the multiple fit started from the
//!    single fits; wall time, iterations, time per iteration and per shot-iteration (target: the
//!    cost per iteration linear in the number of shots — constant per shot-iteration).
//!
//! Without `--bench` (e.g. `cargo test --benches`) it only checks that it starts.

use rangefit::campaign::{outputs, run_campaign, Campaign, RunOptions, Silent};
use rangefit::fit::{fit_group, fit_shot, FitConfig};
use rangefit::input::load_shot;
use rangefit::simulate::synth::{load_spec, resolve_facility, simulate_shot, write_shot};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Runs of each measurement; the best (least disturbed) is reported.
const REPEATS: usize = 3;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn make_shots(dir: &Path, n: usize) -> Vec<PathBuf> {
    (1..=n)
        .map(|k| {
            let spec =
                load_spec(&root().join(format!("ranges/campaign/specs/C-{k:02}.toml"))).unwrap();
            let facility = resolve_facility(&spec).unwrap();
            let shot = simulate_shot(&spec, &facility).unwrap();
            write_shot(&shot, &spec, &facility, &dir.join("shots"))
                .unwrap()
                .shot
        })
        .collect()
}

fn main() {
    if !std::env::args().any(|a| a == "--bench") {
        println!("campaign benchmark: run with `cargo bench --bench campaign`");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let shots = make_shots(dir.path(), 12);
    std::fs::copy(
        root().join("ranges/campaign/fit.toml"),
        dir.path().join("fit.toml"),
    )
    .unwrap();
    let path = dir.path().join("bench.campaign.toml");
    std::fs::write(
        &path,
        "name = \"bench\"\nshots = [\"shots/*.toml\"]\nconfig = \"fit.toml\"\n",
    )
    .unwrap();
    let campaign = Campaign::load(&path).unwrap();
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    println!("campaign of {} shots, {cores} cores", campaign.shots.len());

    let mut best = [f64::INFINITY; 2];
    let mut summaries: Vec<String> = vec![];
    for rep in 0..REPEATS {
        for (i, jobs) in [1usize, 2].into_iter().enumerate() {
            let t = Instant::now();
            let run = run_campaign(&campaign, RunOptions { jobs }, &Silent).unwrap();
            let s = t.elapsed().as_secs_f64();
            assert!(run.all_succeeded(), "{:?}", run.failures());
            best[i] = best[i].min(s);
            println!("  run {}: --jobs {jobs}: {s:.2} s", rep + 1);
            if rep == 0 {
                summaries.push(outputs::rows_csv(&outputs::shot_rows(&run), "shot"));
            }
        }
    }
    println!(
        "12 shots: --jobs 1 {:.2} s, --jobs 2 {:.2} s (best of {REPEATS}): speed-up {:.2}x; \
         summaries identical: {}",
        best[0],
        best[1],
        best[0] / best[1],
        summaries.windows(2).all(|w| w[0] == w[1])
    );

    // Group fit against the number of shots.
    let config = FitConfig::load(&dir.path().join("fit.toml")).unwrap();
    let loaded: Vec<_> = shots.iter().map(|p| load_shot(p).unwrap()).collect();
    let singles: Vec<_> = loaded
        .iter()
        .map(|s| Some(fit_shot(s, &config).unwrap()))
        .collect();
    println!("group fit (started from the single fits; best of {REPEATS}):");
    println!("  shots   wall (s)   iterations   s/iteration   ms/(shot·iteration)");
    for n in [2usize, 4, 8] {
        // Every other shot from C-01, so each group spans the campaign's Mach range.
        let idx: Vec<usize> = (0..n).map(|k| (k * 12 / n).min(11)).collect();
        let refs: Vec<_> = idx.iter().map(|&i| &loaded[i]).collect();
        let starts: Vec<_> = idx.iter().map(|&i| singles[i].clone()).collect();
        let (mut wall, mut iters) = (f64::INFINITY, 0);
        for _ in 0..REPEATS {
            let t = Instant::now();
            let g = fit_group("bench", &refs, &config, &starts).unwrap();
            let s = t.elapsed().as_secs_f64();
            if s < wall {
                wall = s;
                iters = g.iterations.max(1);
            }
        }
        println!(
            "  {n:>5}   {wall:>8.2}   {iters:>10}   {:>11.3}   {:>19.1}",
            wall / iters as f64,
            1e3 * wall / (iters * n) as f64
        );
    }
}
