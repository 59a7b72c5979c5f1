//! Cost of `rangefit flight` on the bundled Mars entry (issue 20: "one `--samples 200` run
//! completes in ≤ 30 s on 2 cores"): `cargo bench --bench flight`. Two measurements, from the same
//! run: the nominal flight alone (its 6-DoF, envelope and similitude table) and the flight with 200
//! sampled re-flights on the machine's threads (rayon's default pool).

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use rangefit::flight::result::FlightCase;
use rangefit::flight::{fly_all, FlightSettings};
use std::path::Path;

fn case() -> FlightCase {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    rangefit::app::flight::load_case(&root.join("ranges/flight/mars-entry.flight.toml"), 0, false)
        .unwrap()
        .case
}

fn bench(c: &mut Criterion) {
    let case = case();
    let mut g = c.benchmark_group("flight");
    g.sample_size(10);
    for samples in [0, 200] {
        let settings = FlightSettings { samples, seed: 0 };
        g.bench_function(format!("mars-entry --samples {samples}"), |b| {
            b.iter(|| fly_all(black_box(&case), black_box(&settings), &|| {}).unwrap())
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
