//! Benchmark of one full fit: the reference capsule REF-CAP-01 from its shot file with the eight free
//! terms of `tests/data/ref-cap-01.fit.toml` (18 free parameters with the initial state), the finner
//! and the shell references with theirs, the wrong-spin shell (a model that cannot describe its
//! data), plus one
//! linearisation (residuals + dual Jacobian, as the solver iterates) and one residual evaluation at
//! the automatic start point; the spark-range shell EX-SHL-01 with its spin from the motion, from
//! the twist and given. The shot and configuration are loaded once, outside the timing.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use rangefit::fit::build::{ProblemSpec, Stage};
use rangefit::fit::start::start_points;
use rangefit::fit::{fit_shot, FitConfig};
use rangefit::input::load_shot;
use rangefit::physics::{Coefficient, FlightContext};
use std::collections::BTreeSet;
use std::path::Path;

fn bench_fit(c: &mut Criterion) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let shot = load_shot(&root.join("tests/data/reference/REF-CAP-01.toml")).unwrap();
    let config = FitConfig::load(&root.join("tests/data/ref-cap-01.fit.toml")).unwrap();

    // The problem at the automatic start (the first candidate), as the fit builds it.
    let ctx = FlightContext::new(&shot.body, &shot.atmosphere, shot.facility.gravity_m_s2);
    let sp = start_points(&shot, &ctx, &config).unwrap().remove(0);
    let start =
        |k: &rangefit::fit::config::TermKey| match (k.coefficient, k.alpha_power, k.mach_power) {
            (Coefficient::CA, 0, 0) => sp.ca0,
            (Coefficient::CN, 1, 0) => sp.cna,
            (Coefficient::Cm, 1, 0) => sp.cma,
            (Coefficient::Cmqs, 0, 0) => sp.cmqs0,
            _ => 0.0,
        };
    let lay = ProblemSpec {
        shots: &[&shot],
        ctxs: &[ctx],
        config: &config,
        mach_ref: config.mach_ref.unwrap_or(2.5),
    }
    .build(&Stage {
        free_terms: &config.free,
        zero_terms: &[],
        aero_start: &start,
        states: &[sp.state],
        rejected: &[BTreeSet::new()],
    });
    let (problem, p0) = (lay.problem, lay.p0);
    println!(
        "REF-CAP-01: {} free parameters, {} residuals",
        problem.n_params(),
        problem.n_residuals()
    );

    let mut g = c.benchmark_group("fit");
    g.sample_size(10);
    g.bench_function("fit_shot REF-CAP-01 (8 terms)", |b| {
        b.iter(|| fit_shot(black_box(&shot), black_box(&config)).unwrap())
    });
    // The other two references with their truths' terms: the finner (slow roll, roll measured)
    // and the spin-stabilised shell (10 783 rad/s; the non-rolling frame sets its steps).
    for (id, cfg) in [
        ("REF-FIN-01", "ref-fin-01.fit.toml"),
        ("REF-SHL-01", "ref-shl-01.fit.toml"),
    ] {
        let other = load_shot(&root.join(format!("tests/data/reference/{id}.toml"))).unwrap();
        let other_cfg = FitConfig::load(&root.join("tests/data").join(cfg)).unwrap();
        g.bench_function(format!("fit_shot {id}"), |b| {
            b.iter(|| fit_shot(black_box(&other), black_box(&other_cfg)).unwrap())
        });
    }
    g.finish();

    // A fit that cannot describe its data: the spinner REF-SHL-01 with its spin held at the
    // wrong sense (as in tests/spin_failure.rs). It must end early, at its own poor minimum or
    // stopped with a status that says why.
    let shell = load_shot(&root.join("tests/data/reference/REF-SHL-01.toml")).unwrap();
    let wrong: rangefit::fit::config::FitConfigFile = toml::from_str(
        "mach_ref = 2.45\n[terms]\nCA = [\"a0\", \"a2\"]\nCN = [\"a1\"]\nCm = [\"a1\"]\n\
         Cmqs = [\"a0\"]\nCnp = [\"a1\"]\n[fixed]\n\"Clp.a0\" = -0.015\n[initial]\n\
         p_rad_s = -10783.0\n",
    )
    .unwrap();
    let wrong = FitConfig::from_file(wrong, Path::new("<wrong spin>")).unwrap();
    let f = fit_shot(&shell, &wrong).unwrap();
    println!(
        "REF-SHL-01 with the wrong spin: {:?}, {} iterations, χ²_ν {:.2}",
        f.status, f.iterations, f.reduced_chi2
    );
    let mut g = c.benchmark_group("failure");
    g.sample_size(10);
    g.bench_function("fit_shot REF-SHL-01 with the wrong spin", |b| {
        b.iter(|| fit_shot(black_box(&shell), black_box(&wrong)).unwrap())
    });
    g.finish();

    // The spark-range shell EX-SHL-01 (roll not measured) three ways (fit.md, the three ways a
    // spin is known): no spin given (from the yaw motion's arms), the gun's twist, the spin given
    // (held at the launch spin): the cost of estimating the spin, as ratios from one run.
    let shl = load_shot(&root.join("ranges/examples/EX-SHL-01.toml")).unwrap();
    let base = std::fs::read_to_string(root.join("ranges/examples/EX-SHL-01.fit.toml")).unwrap();
    let spin_cfg = |extra: &str| {
        let f: rangefit::fit::config::FitConfigFile =
            toml::from_str(&format!("{base}\n{extra}")).unwrap();
        FitConfig::from_file(f, Path::new("<EX-SHL-01>")).unwrap()
    };
    let mut g = c.benchmark_group("spin");
    g.sample_size(10);
    for (name, cfg) in [
        ("from the motion", spin_cfg("")),
        (
            "from the twist",
            spin_cfg("[initial]\ntwist_calibres = 37.0\n"),
        ),
        ("given", spin_cfg("[initial]\np_rad_s = 4528.4\n")),
    ] {
        g.bench_function(format!("fit_shot EX-SHL-01, spin {name}"), |b| {
            b.iter(|| fit_shot(black_box(&shl), black_box(&cfg)).unwrap())
        });
    }
    g.finish();

    let mut g = c.benchmark_group("problem");
    g.sample_size(20);
    g.bench_function("linearise at start (Jacobian tolerance 1e-6)", |b| {
        b.iter(|| problem.linearise(black_box(&p0)).unwrap())
    });
    g.bench_function("residuals at start", |b| {
        b.iter(|| problem.residuals(black_box(&p0)).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench_fit);
criterion_main!(benches);
