//! The shot-to-shot scatter estimate of a group (`fit::group::repeatability::estimate`, issue 19)
//! on the members' single fits as the bundled campaigns write them: `cargo bench --bench
//! repeatability`. Two groups: the capsule campaign's Mach bin M2.5–3.0 (4 members, 8 terms) and
//! the repeatability campaign's "all shots" (10 members, 6 terms). The group fit itself is not
//! timed (`benches/campaign.rs` does).

use criterion::{criterion_group, criterion_main, Criterion};
use rangefit::fit::group::repeatability::estimate;
use rangefit::fit::{FitConfig, FitResult};
use std::path::PathBuf;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The committed single fits `report/<dir><id>.fit.json` and the campaign's fit configuration.
fn members(dir: &str, ids: &[&str], config: &str) -> (Vec<FitResult>, FitConfig) {
    let fits = ids
        .iter()
        .map(|id| {
            let p = root().join(format!("report/{dir}{id}.fit.json"));
            serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap()
        })
        .collect();
    (fits, FitConfig::load(&root().join(config)).unwrap())
}

fn bench(c: &mut Criterion) {
    let cases = [
        (
            "capsule M2.5-3.0 (4 members, 8 terms)",
            members(
                "",
                &["C-08", "C-09", "C-10", "C-11"],
                "ranges/campaign/fit.toml",
            ),
        ),
        (
            "repeatability all shots (10 members, 6 terms)",
            members(
                "repeatability/",
                &[
                    "R-01", "R-02", "R-03", "R-04", "R-05", "R-06", "R-07", "R-08", "R-09", "R-10",
                ],
                "ranges/repeatability/fit.toml",
            ),
        ),
    ];
    for (name, (fits, config)) in &cases {
        let mach_ref = fits[0].mach_ref;
        c.bench_function(name, |b| {
            b.iter(|| estimate(fits, &config.free, mach_ref, None).expect("an estimate"))
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
