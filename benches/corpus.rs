//! The distribution of fit times, not the median (a scripted benchmark, `harness = false`):
//! `cargo bench --bench corpus`.
//!
//! The corpus (`tests/common/corpus.rs`): the three reference shots, the 40 start-robustness shots
//! (capsule, finner, HFF cone), the eight Basic Finner shots of `tests/data/basic-finner` fitted
//! with the spin free and four start candidates (the tail of issue 23), and 16 spinner twins. Each
//! shot is fitted `REPEATS` times with the start candidates raced (`settings.race_starts`, the
//! default) and as many times with every candidate run to its budget (the behaviour before the
//! race), alternating, so both see the same machine load; the median time of each is kept.
//!
//! Printed: per body class the median, 90th percentile and largest fit time and max/median, for
//! both; the ratio of the slowest fit to the REF-CAP-01 fit; and per shot, whether the winner and
//! the final χ² are the same (to [`CHI2_REL_TOL`]) with and without the race. It fails (exit 1)
//! if any winner or χ² differs.
//!
//! Without `--bench` (e.g. `cargo test --benches`) it only checks that it starts.

#[path = "../tests/common/mod.rs"]
#[allow(unused_imports)]
mod common;

use rangefit::fit::{fit_shot, FitConfig, FitResult};
use std::collections::BTreeMap;
use std::time::Instant;

/// Fits of each shot and setting; the median is kept.
const REPEATS: usize = 5;
/// Spinner twins in the corpus.
const SPINNERS: u64 = 16;
/// The raced and the exhaustive start must end at the same χ² to this relative tolerance.
const CHI2_REL_TOL: f64 = 1e-6;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// The `q` quantile (nearest rank) of sorted values.
fn quantile(sorted: &[f64], q: f64) -> f64 {
    let k = ((q * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len());
    sorted[k - 1]
}

/// A fit and its median time over `REPEATS` runs.
fn timed(shot: &rangefit::input::Shot, config: &FitConfig, times: &mut Vec<f64>) -> FitResult {
    let t = Instant::now();
    let fit = fit_shot(shot, config).expect("the corpus shots can be fitted");
    times.push(t.elapsed().as_secs_f64());
    fit
}

struct Row {
    class: &'static str,
    id: String,
    raced_s: f64,
    full_s: f64,
    same_winner: bool,
    chi2_rel: f64,
    iterations: (usize, usize),
}

fn main() {
    if !std::env::args().any(|a| a == "--bench") {
        println!("corpus bench: run with `cargo bench --bench corpus`");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let mut corpus = common::corpus::corpus(dir.path(), SPINNERS);
    // `RANGEFIT_CORPUS_CANDIDATES=1`: every fit with that many start candidates (the cost of the
    // winner alone, against which the race is judged).
    if let Some(n) = std::env::var("RANGEFIT_CORPUS_CANDIDATES")
        .ok()
        .and_then(|v| v.parse::<usize>().ok())
    {
        for c in &mut corpus {
            c.config.settings.start_candidates = n.max(1);
        }
    }
    // `RANGEFIT_CORPUS_ONLY=SPIN-15,BF-05`: those shots only.
    if let Ok(only) = std::env::var("RANGEFIT_CORPUS_ONLY") {
        let ids: Vec<&str> = only.split(',').map(str::trim).collect();
        corpus.retain(|c| ids.contains(&c.id.as_str()) || c.id == "REF-CAP-01");
    }
    println!(
        "{} shots, {REPEATS} fits each with the start raced and {REPEATS} without (one thread)",
        corpus.len()
    );
    // One thread: the fit's own parallel passes would otherwise compete with nothing here, but
    // the figures are those of a campaign worker (one fit per thread).
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let rows: Vec<Row> = pool.install(|| {
        corpus
            .iter()
            .map(|c| {
                let mut exhaustive = c.config.clone();
                exhaustive.settings.race_starts = false;
                let (mut tr, mut tf) = (vec![], vec![]);
                let (mut raced, mut full) = (None, None);
                for _ in 0..REPEATS {
                    raced = Some(timed(&c.shot, &c.config, &mut tr));
                    full = Some(timed(&c.shot, &exhaustive, &mut tf));
                }
                let (raced, full) = (raced.unwrap(), full.unwrap());
                Row {
                    class: c.class,
                    id: c.id.clone(),
                    raced_s: median(tr),
                    full_s: median(tf),
                    same_winner: raced.start.winner == full.start.winner,
                    chi2_rel: ((raced.chi2 - full.chi2) / full.chi2).abs(),
                    iterations: (raced.iterations, full.iterations),
                }
            })
            .collect()
    });

    println!(
        "\n{:<8} {:>10} {:>10} {:>10}  {:<9} {:>7}  {:>5}",
        "shot", "raced ms", "full ms", "full/raced", "winner", "Δχ²/χ²", "iter"
    );
    for r in &rows {
        println!(
            "{:<8} {:>10.1} {:>10.1} {:>10.2}  {:<9} {:>7.1e}  {:>2}/{:<2}",
            r.id,
            1e3 * r.raced_s,
            1e3 * r.full_s,
            r.full_s / r.raced_s,
            if r.same_winner { "same" } else { "DIFFERS" },
            r.chi2_rel,
            r.iterations.0,
            r.iterations.1
        );
    }

    let mut by_class: BTreeMap<&str, (Vec<f64>, Vec<f64>)> = BTreeMap::new();
    for r in &rows {
        let e = by_class.entry(r.class).or_default();
        e.0.push(r.raced_s);
        e.1.push(r.full_s);
    }
    println!(
        "\n{:<9} {:>3}  {:>28}  {:>28}",
        "class", "n", "raced: median  p90  max  max/med", "full: median  p90  max  max/med"
    );
    for (class, (mut a, mut b)) in by_class {
        a.sort_by(f64::total_cmp);
        b.sort_by(f64::total_cmp);
        let line = |v: &[f64]| {
            let m = quantile(v, 0.5);
            format!(
                "{:>7.1} {:>6.1} {:>6.1} {:>6.2}",
                1e3 * m,
                1e3 * quantile(v, 0.9),
                1e3 * v[v.len() - 1],
                v[v.len() - 1] / m
            )
        };
        println!("{class:<9} {:>3}  {}  {}", a.len(), line(&a), line(&b));
    }
    let cap = rows.iter().find(|r| r.id == "REF-CAP-01").unwrap();
    let slowest = |f: fn(&Row) -> f64| {
        rows.iter()
            .max_by(|x, y| f(x).total_cmp(&f(y)))
            .map(|r| (r.id.clone(), f(r)))
            .unwrap()
    };
    let (rid, rs) = slowest(|r| r.raced_s);
    let (fid, fs) = slowest(|r| r.full_s);
    println!(
        "\nslowest fit / REF-CAP-01 fit: raced {rid} {:.2}×, full {fid} {:.2}×",
        rs / cap.raced_s,
        fs / cap.full_s
    );
    let total = |f: fn(&Row) -> f64| rows.iter().map(f).sum::<f64>();
    println!(
        "whole corpus: raced {:.2} s, full {:.2} s ({:.2}×)",
        total(|r| r.raced_s),
        total(|r| r.full_s),
        total(|r| r.full_s) / total(|r| r.raced_s)
    );
    let bad: Vec<&Row> = rows
        .iter()
        .filter(|r| !r.same_winner || r.chi2_rel.is_nan() || r.chi2_rel > CHI2_REL_TOL)
        .collect();
    if bad.is_empty() {
        println!("every winner and final χ² the same with and without the race");
    } else {
        for r in &bad {
            println!(
                "DIFFERS: {} (winner {}, Δχ²/χ² {:.1e})",
                r.id,
                if r.same_winner { "same" } else { "differs" },
                r.chi2_rel
            );
        }
        std::process::exit(1);
    }
}
