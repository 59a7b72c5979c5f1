//! Cost of a fit with a coefficient table against the polynomial fit of the same shot (issue 18:
//! "an 8-knot table costs ≤ 1.5× the polynomial fit"): `cargo bench --bench tables`. The shot is
//! the table twin `tests/data/tables/T-CAP.toml` (simulated once, outside the timing); the static
//! terms are polynomials in every case, C_mqs is a0 + a2 α_t² + a4 α_t⁴, the 5-knot cubic table of
//! `tests/data/tables/t-cap.fit.toml`, or an 8-knot cubic table.
//!
//! A second group, `tables_jacobian`, times one linearisation (a simulation and the exact
//! Jacobian) at each fit's solution, the problem rebuilt there ([`at_solution`]): the polynomial
//! model with the coarse Jacobian its fit iterates with and with the accurate one, and the 8-knot
//! table with the accurate one, the only one it converges with (docs/performance.md, "Tables,
//! third pass"). It prints each mesh's steps and columns, so that the cost of a table's own
//! arithmetic (its interpolation in the replay) can be told from that of its finer mesh and its
//! extra columns.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use rangefit::fit::build::at_solution::at_solution;
use rangefit::fit::build::JACOBIAN_TOLERANCE;
use rangefit::fit::config::FitConfigFile;
use rangefit::fit::{fit_shot, FitConfig};
use rangefit::input::load_shot;
use rangefit::simulate::synth::{load_spec, resolve_facility, simulate_shot};
use rangefit::simulate::write::write_shot;
use std::path::Path;

const STATIC: &str =
    "mach_ref = 2.5\n[terms]\nCA = [\"a0\", \"a2\", \"m1\"]\nCN = [\"a1\"]\nCm = [\"a1\", \"a3\"]\n";

fn config(tail: &str) -> FitConfig {
    let f: FitConfigFile = toml::from_str(&format!("{STATIC}{tail}")).unwrap();
    FitConfig::from_file(f, Path::new("<bench>")).unwrap()
}

fn bench(c: &mut Criterion) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = tempfile::tempdir().unwrap();
    let spec = load_spec(&root.join("tests/data/tables/T-CAP.toml")).unwrap();
    let facility = resolve_facility(&spec).unwrap();
    let written = write_shot(
        &simulate_shot(&spec, &facility).unwrap(),
        &spec,
        &facility,
        dir.path(),
    )
    .unwrap();
    let shot = load_shot(&written.shot).unwrap();
    let cases = [
        ("T-CAP polynomial Cmqs a0 a2 a4", config("Cmqs = [\"a0\", \"a2\", \"a4\"]\n")),
        (
            "T-CAP 5-knot cubic table",
            FitConfig::load(&root.join("tests/data/tables/t-cap.fit.toml")).unwrap(),
        ),
        (
            "T-CAP 8-knot cubic table",
            config("[tables.Cmqs]\nalpha_deg = [0, 4, 8, 12, 16, 20, 25, 30]\ninterpolation = \"cubic\"\n"),
        ),
    ];
    let mut g = c.benchmark_group("tables");
    g.sample_size(10);
    for (name, cfg) in &cases {
        let fit = fit_shot(&shot, cfg).unwrap();
        println!(
            "{name}: {} in {} iterations, χ² {:.3}",
            fit.status, fit.iterations, fit.chi2
        );
        g.bench_function(*name, |b| {
            b.iter(|| fit_shot(black_box(&shot), black_box(cfg)).unwrap())
        });
    }
    g.finish();

    let mut g = c.benchmark_group("tables_jacobian");
    g.sample_size(20);
    let solved = |cfg: &FitConfig| {
        let fit = fit_shot(&shot, cfg).unwrap();
        at_solution(&shot, cfg, &fit).unwrap()
    };
    let poly = solved(&cases[0].1);
    let table = solved(&cases[2].1);
    let mut coarse = poly.problem.clone();
    coarse.jacobian_tolerance = Some(JACOBIAN_TOLERANCE);
    let jacobians = [
        ("polynomial, coarse Jacobian", &coarse, &poly.p),
        ("polynomial, accurate Jacobian", &poly.problem, &poly.p),
        ("8-knot table, accurate Jacobian", &table.problem, &table.p),
    ];
    for (name, problem, p) in jacobians {
        let lin = problem.linearise(p).unwrap();
        let mesh = problem.evaluate(p).unwrap().records[0].len();
        let replayed = match problem.jacobian_tolerance {
            Some(tol) => {
                let mut q = (*problem).clone();
                q.integrator.tolerance = tol;
                q.evaluate(p).unwrap().records[0].len()
            }
            None => mesh,
        };
        println!(
            "{name}: {} columns, accurate mesh {mesh} steps, Jacobian replayed on {replayed}",
            lin.blocks[0].0.len()
        );
        g.bench_function(name, |b| {
            b.iter(|| problem.linearise(black_box(p)).unwrap())
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
