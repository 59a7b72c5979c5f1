//! Benchmarks of the model on the reference capsule REF-CAP-01: one right-hand-side evaluation (f64
//! and dual, body and non-rolling frame), one trajectory over its 48 stations (f64 at several tolerances), and its dual replay
//! (the cost of a fit Jacobian with 8 parameters).

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use num_dual::DualSVec64;
use rangefit::physics::eom::{derivative, derivative_nonrolling, nonrolling_from_body};
use rangefit::physics::{AeroModel, Atmosphere, BodyProperties, FlightContext, StateVector};
use rangefit::simulate::spec::{aero_from_file, AeroTermsFile, InitialStateFile};
use rangefit::simulate::{propagate, replay, IntegratorSettings};
use serde::Deserialize;

/// Dual width of the Jacobian benchmarks: 8 fitted parameters.
const N: usize = 8;

#[derive(Deserialize)]
struct ModelFile {
    mass_kg: f64,
    diameter_m: f64,
    ixx_kg_m2: f64,
    iyy_kg_m2: f64,
    izz_kg_m2: Option<f64>,
}
#[derive(Deserialize)]
struct AtmosphereFile {
    pressure_pa: f64,
    temperature_k: f64,
}
#[derive(Deserialize)]
struct CaseFile {
    model: ModelFile,
    atmosphere: AtmosphereFile,
    aero: AeroTermsFile,
    mach_ref: f64,
    initial: InitialStateFile,
}
#[derive(Deserialize)]
struct RowFile {
    t_s: f64,
}
#[derive(Deserialize)]
struct TruthFile {
    case: CaseFile,
    rows: Vec<RowFile>,
}

/// REF-CAP-01: context, model, initial state and the 48 station times.
fn capsule() -> (FlightContext, AeroModel, StateVector<f64>, Vec<f64>) {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/reference/REF-CAP-01.truth.json"
    );
    let truth: TruthFile = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let c = truth.case;
    let body = BodyProperties {
        mass_kg: c.model.mass_kg,
        diameter_m: c.model.diameter_m,
        ixx_kg_m2: c.model.ixx_kg_m2,
        iyy_kg_m2: c.model.iyy_kg_m2,
        izz_kg_m2: c.model.izz_kg_m2.unwrap_or(c.model.iyy_kg_m2),
        products_kg_m2: [0.0; 3],
        xcg_m: None,
    };
    let atm = Atmosphere::dry_air(c.atmosphere.pressure_pa, c.atmosphere.temperature_k);
    (
        FlightContext::new(&body, &atm, 9.80665),
        aero_from_file(&c.aero, c.mach_ref).unwrap(),
        c.initial.state_vector(),
        truth.rows.iter().map(|r| r.t_s).collect(),
    )
}

/// The initial state in duals, seeded on its first N components (any seeding costs the same).
fn dual_state(y0: &StateVector<f64>) -> StateVector<DualSVec64<N>> {
    std::array::from_fn(|i| {
        let d = DualSVec64::from_re(y0[i]);
        if i < N {
            d.derivative(i)
        } else {
            d
        }
    })
}

fn benches(c: &mut Criterion) {
    let (ctx, aero, y0, times) = capsule();
    let aero_d = aero.lift::<DualSVec64<N>>();
    let y0_d = dual_state(&y0);

    c.bench_function("rhs_f64", |b| {
        b.iter(|| derivative(black_box(&y0), &ctx, black_box(&aero)))
    });
    c.bench_function("rhs_dual8", |b| {
        b.iter(|| derivative(black_box(&y0_d), &ctx, black_box(&aero_d)))
    });
    let z0 = nonrolling_from_body(&y0);
    let z0_d = nonrolling_from_body(&y0_d);
    c.bench_function("rhs_nonrolling_f64", |b| {
        b.iter(|| derivative_nonrolling(black_box(&z0), &ctx, black_box(&aero)))
    });
    c.bench_function("rhs_nonrolling_dual8", |b| {
        b.iter(|| derivative_nonrolling(black_box(&z0_d), &ctx, black_box(&aero_d)))
    });

    for (name, tolerance) in [
        ("trajectory_48_stations_tol1e-10", 1e-10),
        ("trajectory_48_stations_tol1e-9", 1e-9),
        ("trajectory_48_stations_tol1e-8", 1e-8),
    ] {
        let settings = IntegratorSettings {
            tolerance,
            ..Default::default()
        };
        c.bench_function(name, |b| {
            b.iter(|| propagate(&ctx, &aero, 0.0, black_box(y0), &times, settings).unwrap())
        });
    }

    let prop = propagate(&ctx, &aero, 0.0, y0, &times, IntegratorSettings::default()).unwrap();
    c.bench_function("replay_48_stations_dual8", |b| {
        b.iter(|| replay(&ctx, &aero_d, black_box(y0_d), &prop.record))
    });
}

criterion_group!(model, benches);
criterion_main!(model);
