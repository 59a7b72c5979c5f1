//! Campaign benchmarks (a scripted benchmark, `harness = false`): `cargo bench --bench campaign`.
//!
//! 1. **Parallel speed-up**: a 12-shot campaign (the bundled specs C-01 … C-12, simulated into a
//!    temporary folder) fitted with `jobs = 1` and `jobs = 2`; best of `REPEATS` wall times each,
//!    and the speed-up (target ≥ 1.6× on two cores). The summaries of both runs are compared too.
//! 2. **Group-fit cost against the number of shots** (2, 8, 32): the multiple fit started from the
//!    single fits; wall time, iterations, time per iteration and per shot-iteration (target: the
//!    cost per iteration linear in the number of shots — constant per shot-iteration; issue 12:
//!    ms/(shot·iteration) from 2 to 32 shots grows ≤ 1.2×). The 32 shots are the 12 bundled specs
//!    simulated again with other noise seeds (see [`make_pool`]). Every repeat runs all group
//!    sizes in turn, so the ratios compare runs made under the same machine load.
//!
//! Without `--bench` (e.g. `cargo test --benches`) it only checks that it starts.
//! `RANGEFIT_BENCH_PART=2` runs only part 2.

use rangefit::campaign::{outputs, run_campaign, Campaign, RunOptions, Silent};
use rangefit::fit::{fit_group, fit_shot, FitConfig};
use rangefit::input::load_shot;
use rangefit::simulate::synth::{load_spec, resolve_facility, simulate_shot};
use rangefit::simulate::write::write_shot;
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

/// Shots for the group benchmark: spec `C-((k mod 12) + 1)` for k = 0…n−1, its noise seed moved by
/// 1000 per pass over the 12 specs (the first pass is the bundled campaign itself), ids suffixed
/// with the pass, written into `dir/pool`.
fn make_pool(dir: &Path, n: usize) -> Vec<PathBuf> {
    (0..n)
        .map(|k| {
            let (pass, i) = (k / 12, k % 12 + 1);
            let mut spec =
                load_spec(&root().join(format!("ranges/campaign/specs/C-{i:02}.toml"))).unwrap();
            if pass > 0 {
                spec.seed += 1000 * pass as u64;
                spec.id = format!("{}-{pass}", spec.id);
            }
            let facility = resolve_facility(&spec).unwrap();
            let shot = simulate_shot(&spec, &facility).unwrap();
            write_shot(&shot, &spec, &facility, &dir.join("pool"))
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
    if std::env::var("RANGEFIT_BENCH_PART").is_ok_and(|v| v == "2") {
        group_scaling(dir.path());
        return;
    }
    make_shots(dir.path(), 12);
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
    group_scaling(dir.path());
}

/// Part 2: group-fit cost at 2, 8 and 32 shots.
fn group_scaling(dir: &Path) {
    const SIZES: [usize; 3] = [2, 8, 32];
    const POOL: usize = 32;
    let config = FitConfig::load(&root().join("ranges/campaign/fit.toml")).unwrap();
    let pool = make_pool(dir, POOL);
    let loaded: Vec<_> = pool.iter().map(|p| load_shot(p).unwrap()).collect();
    let singles: Vec<_> = loaded
        .iter()
        .map(|s| Some(fit_shot(s, &config).unwrap()))
        .collect();
    println!("group fit (started from the single fits; {REPEATS} repeats, each over all sizes):");
    println!("  repeat   shots   wall (s)   iterations   s/iteration   ms/(shot·iteration)");
    let mut per = vec![vec![]; SIZES.len()];
    for rep in 0..REPEATS {
        for (si, &n) in SIZES.iter().enumerate() {
            // Evenly spaced over the pool, so each group spans the campaign's Mach range.
            let idx: Vec<usize> = (0..n).map(|k| k * POOL / n).collect();
            let refs: Vec<_> = idx.iter().map(|&i| &loaded[i]).collect();
            let starts: Vec<_> = idx.iter().map(|&i| singles[i].clone()).collect();
            let t = Instant::now();
            let g = fit_group("bench", &refs, &config, &starts).unwrap();
            let wall = t.elapsed().as_secs_f64();
            let iters = g.iterations.max(1);
            let c = 1e3 * wall / (iters * n) as f64;
            per[si].push(c);
            println!(
                "  {:>6}   {n:>5}   {wall:>8.2}   {iters:>10}   {:>11.3}   {c:>19.2}   ({:?})",
                rep + 1,
                wall / iters as f64,
                g.status
            );
        }
        println!(
            "  repeat {}: ms/(shot·iteration) ratio 32/2 shots = {:.2}, 8/2 = {:.2}",
            rep + 1,
            per[2][rep] / per[0][rep],
            per[1][rep] / per[0][rep]
        );
    }
    let best: Vec<f64> = per
        .iter()
        .map(|v| v.iter().cloned().fold(f64::INFINITY, f64::min))
        .collect();
    println!(
        "best of {REPEATS}: {:.2} / {:.2} / {:.2} ms per shot-iteration at 2 / 8 / 32 shots; \
         ratio 32/2 = {:.2} (target ≤ 1.2)",
        best[0],
        best[1],
        best[2],
        best[2] / best[0]
    );
}
