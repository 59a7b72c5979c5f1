//! Cost of a fit with a coefficient table against the polynomial fit of the same shot (issue 18:
//! "an 8-knot table costs ≤ 1.5× the polynomial fit"): `cargo bench --bench tables`. The shot is
//! the table twin `tests/data/tables/T-CAP.toml` (simulated once, outside the timing); the static
//! terms are polynomials in every case, C_mqs is a0 + a2 α_t² + a4 α_t⁴, the 5-knot cubic table of
//! `tests/data/tables/t-cap.fit.toml`, or an 8-knot cubic table.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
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
}

criterion_group!(benches, bench);
criterion_main!(benches);
