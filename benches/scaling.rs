//! Scaling of one fit (criterion): fit time against the number of stations (16, 48, 200 uniform
//! stations over the 207 m of the clustered range, the example capsule EX-CAP-01 simulated on each)
//! and against the number of free aerodynamic terms (4, 8, 14 on the reference capsule REF-CAP-01).
//! The table of medians is in `docs/performance.md`. Shots are simulated into a temporary folder
//! once, outside the timing.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use rangefit::fit::config::FitConfigFile;
use rangefit::fit::{fit_shot, FitConfig};
use rangefit::input::load_shot;
use rangefit::simulate::synth::{load_spec, resolve_facility, simulate_shot};
use rangefit::simulate::write::write_shot;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A facility of `n` uniform stations from 2 m to 207 m, with the clustered range's precision.
fn uniform_facility(n: usize) -> String {
    let mut s = format!(
        "name = \"uniform-{n}\"\ndescription = \"{n} uniform stations over 207 m (benchmark)\"\n\
         gravity_m_s2 = 9.80665\n[sigma]\nposition_m = 0.0005\nangle_deg = 0.15\n"
    );
    for k in 0..n {
        let x = 2.0 + 205.0 * k as f64 / (n - 1) as f64;
        s.push_str(&format!(
            "[[station]]\nid = \"S{:02}\"\nx_m = {x:.4}\n",
            k + 1
        ));
    }
    s
}

/// EX-CAP-01 simulated on `n` uniform stations; returns the shot file.
fn capsule_on(n: usize, dir: &Path) -> PathBuf {
    let spec_text = std::fs::read_to_string(root().join("ranges/examples/specs/EX-CAP-01.toml"))
        .unwrap()
        .replace(
            "facility = \"arf-207m\"",
            &format!("facility = \"uniform-{n}.toml\""),
        )
        .replace("id = \"EX-CAP-01\"", &format!("id = \"N{n}\""));
    // Without the lost plate (its station id need not exist on the uniform ranges).
    let spec_text = match spec_text.find("[[missing]]") {
        Some(i) => spec_text[..i].to_string(),
        None => spec_text,
    };
    std::fs::write(dir.join(format!("uniform-{n}.toml")), uniform_facility(n)).unwrap();
    let spec_path = dir.join(format!("N{n}.spec.toml"));
    std::fs::write(&spec_path, spec_text).unwrap();
    let spec = load_spec(&spec_path).unwrap();
    let facility = resolve_facility(&spec).unwrap();
    let shot = simulate_shot(&spec, &facility).unwrap();
    write_shot(&shot, &spec, &facility, &dir.join("shots"))
        .unwrap()
        .shot
}

fn config(terms: &str) -> FitConfig {
    let text = format!("mach_ref = 2.5\n[terms]\n{terms}");
    let file: FitConfigFile = toml::from_str(&text).unwrap();
    FitConfig::from_file(file, Path::new("<bench>")).unwrap()
}

/// The capsule's true terms (8).
const TRUE_TERMS: &str =
    "CA = [\"a0\", \"a2\", \"m1\"]\nCN = [\"a1\"]\nCm = [\"a1\", \"a3\"]\nCmqs = [\"a0\", \"a2\"]\n";

fn bench_scaling(c: &mut Criterion) {
    let dir = tempfile::tempdir().unwrap();
    let mut g = c.benchmark_group("stations");
    g.sample_size(10);
    let truth = config(TRUE_TERMS);
    for n in [16usize, 48, 200] {
        let shot = load_shot(&capsule_on(n, dir.path())).unwrap();
        let fit = fit_shot(&shot, &truth).unwrap();
        println!(
            "{n} stations: {:?}, {} iterations, χ²_ν {:.3}",
            fit.status, fit.iterations, fit.reduced_chi2
        );
        g.bench_function(format!("EX-CAP-01 on {n} stations (8 terms)"), |b| {
            b.iter(|| fit_shot(black_box(&shot), black_box(&truth)).unwrap())
        });
    }
    g.finish();

    let shot = load_shot(&root().join("tests/data/reference/REF-CAP-01.toml")).unwrap();
    let mut g = c.benchmark_group("terms");
    g.sample_size(10);
    for (n, terms) in [
        (
            4,
            "CA = [\"a0\"]\nCN = [\"a1\"]\nCm = [\"a1\"]\nCmqs = [\"a0\"]\n",
        ),
        (8, TRUE_TERMS),
        (
            14,
            "CA = [\"a0\", \"a2\", \"a4\", \"m1\"]\nCN = [\"a1\", \"a3\"]\n\
             Cm = [\"a1\", \"a3\", \"a5\", \"a1m1\"]\nCmqs = [\"a0\", \"a2\", \"a4\", \"m1\"]\n",
        ),
    ] {
        let cfg = config(terms);
        assert_eq!(cfg.free.len(), n);
        let fit = fit_shot(&shot, &cfg).unwrap();
        println!(
            "{n} terms: {:?}, {} iterations, χ²_ν {:.3}",
            fit.status, fit.iterations, fit.reduced_chi2
        );
        g.bench_function(format!("REF-CAP-01 with {n} free terms"), |b| {
            b.iter(|| fit_shot(black_box(&shot), black_box(&cfg)).unwrap())
        });
    }
    g.finish();
}

criterion_group!(benches, bench_scaling);
criterion_main!(benches);
