//! Dynamic stability (issue 13): closed forms, the inverse, delta-method σ vs Monte Carlo, and
//! theory vs 6-DoF (the amplitude envelope and the limit cycle of simulated capsules).

use nalgebra::{DMatrix, DVector};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use rangefit::analysis::coefficients::FittedCoefficients;
use rangefit::analysis::envelope::envelope;
use rangefit::analysis::stability::{
    local_from_effective, planar_weight, EffectivePoint, StabilityBody, StabilityModel,
};
use rangefit::analysis::{sample_flight, time_grid};
use rangefit::fit::result::{CoefficientEstimate, Correlation};
use rangefit::physics::{AeroModel, Atmosphere, BodyProperties, Coefficient, FlightContext, Term};
use rangefit::simulate::spec::InitialStateFile;

/// Closed forms against the formulas: the same arithmetic in another order, rounding only.
const CLOSED_FORM_TOL: f64 = 1e-12;

fn est(c: Coefficient, a: u32, m: u32, v: f64, s: Option<f64>) -> CoefficientEstimate {
    CoefficientEstimate {
        name: format!("{c}{a}{m}"),
        key: format!("{c}.{}", rangefit::physics::aero::exponent_key(a, m)),
        coefficient: c,
        alpha_power: a,
        mach_power: m,
        alpha_form: Default::default(),
        alpha_deg: None,
        mach: None,
        value: v,
        sigma: s,
        sigma_crb: None,
        ci95: None,
        fixed: s.is_none(),
        at_bound: false,
        sigma_colored: None,
        sigma_data: None,
    }
}

/// A capsule-like model: C_mqs up to α_t⁴ with a Mach term.
fn model(terms: Vec<CoefficientEstimate>, corr: Correlation) -> StabilityModel {
    StabilityModel {
        coefficients: FittedCoefficients::new(2.0, &terms, &corr),
        body: StabilityBody {
            mass_kg: 0.62,
            diameter_m: 0.05,
            iyy_kg_m2: 1.1e-4,
        },
        density_kg_m3: 1.2,
        about_rad: None,
    }
}

fn poly_terms() -> Vec<CoefficientEstimate> {
    vec![
        est(Coefficient::CA, 0, 0, 1.5, Some(0.002)),
        est(Coefficient::CA, 0, 1, 0.04, Some(0.003)),
        est(Coefficient::CA, 2, 0, -1.1, Some(0.1)),
        est(Coefficient::CN, 1, 0, 0.3, Some(0.03)),
        est(Coefficient::Cm, 1, 0, -0.12, Some(0.001)),
        est(Coefficient::Cmqs, 0, 0, 0.2, Some(0.03)),
        est(Coefficient::Cmqs, 1, 0, 0.3, Some(0.2)),
        est(Coefficient::Cmqs, 2, 0, -9.0, Some(2.0)),
        est(Coefficient::Cmqs, 3, 0, 4.0, Some(3.0)),
        est(Coefficient::Cmqs, 4, 0, 20.0, Some(10.0)),
        est(Coefficient::Cmqs, 0, 1, 0.1, Some(0.02)),
        est(Coefficient::Cmqs, 2, 1, -2.0, Some(1.0)),
    ]
}

#[test]
fn planar_weights_are_the_cycle_averages() {
    let pi = std::f64::consts::PI;
    let formula = [1.0, 4.0 / (3.0 * pi), 0.25, 8.0 / (15.0 * pi), 0.125];
    for (k, w) in formula.iter().enumerate() {
        assert!(
            (planar_weight(k as u32) - w).abs() < CLOSED_FORM_TOL,
            "w_{k}"
        );
    }
    // Against quadrature of ⟨|sin φ|^k cos²φ⟩/⟨cos²φ⟩ (Simpson, 20 000 intervals on [0, π/2], where
    // the integrand is smooth: error ~1e-17 · k⁴, rounding ~1e-15).
    for k in 0..8u32 {
        let n = 20_000;
        let h = 0.5 * pi / n as f64;
        let f = |p: f64| p.sin().powi(k as i32) * p.cos().powi(2);
        let mut s = f(0.0) + f(0.5 * pi);
        for i in 1..n {
            s += if i % 2 == 1 { 4.0 } else { 2.0 } * f(i as f64 * h);
        }
        let q = 4.0 * s * h / 3.0 / pi;
        assert!(
            (planar_weight(k) - q).abs() < 1e-12,
            "w_{k}: {} vs {q}",
            planar_weight(k)
        );
    }
}

#[test]
fn closed_forms_of_effective_damping_and_xi() {
    let m = model(poly_terms(), Correlation::default());
    let pi = std::f64::consts::PI;
    for mach in [1.5, 2.0, 2.7] {
        let dm: f64 = mach - 2.0;
        for a_deg in [0.5, 2.0, 5.0, 10.0, 20.0] {
            let a: f64 = f64::to_radians(a_deg);
            let eff = 0.2
                + 0.3 * 4.0 / (3.0 * pi) * a
                + -9.0 * a * a / 4.0
                + 4.0 * 8.0 / (15.0 * pi) * a.powi(3)
                + 20.0 * a.powi(4) / 8.0
                + 0.1 * dm
                + -2.0 * dm * a * a / 4.0;
            let circ = 0.2 + 0.3 * a - 9.0 * a * a + 4.0 * a.powi(3) + 20.0 * a.powi(4) + 0.1 * dm
                - 2.0 * dm * a * a;
            assert!((m.cmqs_planar(a, mach).value - eff).abs() < CLOSED_FORM_TOL);
            assert!((m.cmqs_circular(a, mach).value - circ).abs() < CLOSED_FORM_TOL);
            let ca0 = 1.5 + 0.04 * dm;
            let k = 0.62 * 0.05 * 0.05 / (2.0 * 1.1e-4);
            let xi = ca0 - (0.3 - ca0) + k * eff;
            assert!((m.xi(a, mach).value - xi).abs() < CLOSED_FORM_TOL * 10.0);
            let lam = 1.2 * pi * 0.05 * 0.05 / 4.0 * xi / (4.0 * 0.62);
            assert!((m.growth_per_m(a, mach).value - lam).abs() < CLOSED_FORM_TOL);
            // ∂ξ/∂A against a central difference (step 1e-6 rad: truncation ~1e-10, rounding ~1e-9).
            let h = 1e-6;
            let fd = (m.xi(a + h, mach).value - m.xi(a - h, mach).value) / (2.0 * h);
            assert!((m.dxi_da(a, mach) - fd).abs() < 1e-6 * (1.0 + fd.abs()));
        }
    }
}

#[test]
fn limit_cycle_of_a_quadratic_damping_is_its_closed_form() {
    // ξ = 2C_A0 − C_Nα + k(c0 + c2 A²/4) = 0 ⇒ A* = √(−4(2C_A0 − C_Nα + k c0)/(k c2)).
    let terms = vec![
        est(Coefficient::CA, 0, 0, 1.5, Some(0.002)),
        est(Coefficient::CN, 1, 0, 0.3, Some(0.03)),
        est(Coefficient::Cm, 1, 0, -0.12, Some(0.001)),
        est(Coefficient::Cmqs, 0, 0, 0.2, Some(0.03)),
        est(Coefficient::Cmqs, 2, 0, -9.0, Some(2.0)),
    ];
    let m = model(terms, Correlation::default());
    let k = m.body.inertia_factor();
    let want = (-4.0 * (2.7 + k * 0.2) / (k * -9.0)).sqrt();
    let lc = m.limit_cycles(2.0);
    assert_eq!(lc.len(), 1);
    assert!(
        (lc[0].amplitude_rad - want).abs() < 1e-12,
        "{} vs {want}",
        lc[0].amplitude_rad
    );
    assert!(lc[0].stable);
    // A damped body has none in range.
    let damped = model(
        vec![
            est(Coefficient::CA, 0, 0, 1.5, None),
            est(Coefficient::CN, 1, 0, 0.3, None),
            est(Coefficient::Cmqs, 0, 0, -1.0, None),
        ],
        Correlation::default(),
    );
    assert!(damped.limit_cycles(2.0).is_empty());
}

#[test]
fn inverse_round_trips() {
    // Local C_mqs = c00 + c20 α² + c40 α⁴ + c01 (M − M_ref) + c21 α² (M − M_ref).
    let powers = [(0, 0), (2, 0), (4, 0), (0, 1), (2, 1)];
    let truth = [0.15, -8.0, 30.0, 0.05, 3.0];
    let mach_ref = 1.2;
    let m = model(
        powers
            .iter()
            .zip(truth)
            .map(|(&(a, b), v)| est(Coefficient::Cmqs, a, b, v, None))
            .collect(),
        Correlation::default(),
    );
    let m = StabilityModel {
        coefficients: FittedCoefficients {
            mach_ref,
            ..m.coefficients
        },
        ..m
    };
    let mut pts = vec![];
    for mach in [0.8, 1.2, 2.0] {
        for a in [2.0, 5.0, 10.0] {
            let a = f64::to_radians(a);
            pts.push(EffectivePoint {
                mach,
                amplitude_rad: a,
                cmqs_eff: m.cmqs_planar(a, mach).value,
                sigma: None,
            });
        }
    }
    let inv = local_from_effective(&pts, &powers, mach_ref).unwrap();
    for (&(_, _, v), t) in inv.terms.iter().zip(truth) {
        // Tolerance: least squares on a matrix with condition ~1e6 (α⁴ ≈ 1e-4 at 5°).
        assert!((v - t).abs() < 1e-8 * (1.0 + t.abs()), "{v} vs {t}");
    }
    assert!(inv.rms < 1e-12);
    // Forward again: the recovered local polynomial reproduces the table.
    let back = model(
        inv.terms
            .iter()
            .map(|&(a, b, v)| est(Coefficient::Cmqs, a, b, v, None))
            .collect(),
        Correlation::default(),
    );
    let back = StabilityModel {
        coefficients: FittedCoefficients {
            mach_ref,
            ..back.coefficients
        },
        ..back
    };
    for p in &pts {
        let v = back.cmqs_planar(p.amplitude_rad, p.mach).value;
        assert!((v - p.cmqs_eff).abs() < 1e-12);
    }
    // Too few amplitudes for the α⁴ term: an error, not a number.
    let one_amp: Vec<_> = pts
        .iter()
        .copied()
        .filter(|p| p.amplitude_rad < 0.04)
        .collect();
    assert!(local_from_effective(&one_amp, &powers, mach_ref).is_err());
}

/// Delta-method σ vs a Monte Carlo over the covariance (±5 %, the acceptance; with
/// 10 000 draws the sampling error of a σ is ~0.7 %).
#[test]
fn delta_method_sigma_matches_monte_carlo() {
    let terms = vec![
        est(Coefficient::CA, 0, 0, 1.5, Some(0.01)),
        est(Coefficient::CN, 1, 0, 0.3, Some(0.03)),
        est(Coefficient::Cm, 1, 0, -0.12, Some(0.001)),
        est(Coefficient::Cmqs, 0, 0, 0.2, Some(0.03)),
        est(Coefficient::Cmqs, 2, 0, -9.0, Some(0.6)),
    ];
    let names: Vec<String> = terms.iter().map(|t| t.key.clone()).collect();
    let mut r = DMatrix::<f64>::identity(5, 5);
    let mut set = |i: usize, j: usize, v: f64| {
        r[(i, j)] = v;
        r[(j, i)] = v;
    };
    set(3, 4, -0.94);
    set(0, 3, 0.2);
    set(1, 4, 0.1);
    let corr = Correlation {
        names,
        matrix: (0..5)
            .map(|i| (0..5).map(|j| r[(i, j)]).collect())
            .collect(),
    };
    let m = model(terms.clone(), corr);
    let chol = m.coefficients.covariance.clone().cholesky().unwrap().l();
    let mean = DVector::from_vec(m.coefficients.values());
    let mut rng = ChaCha8Rng::seed_from_u64(13);
    let n = 10_000;
    let (a, mach) = (f64::to_radians(10.0), 2.0);
    let lc0 = m.limit_cycles(mach);
    assert_eq!(lc0.len(), 1);
    let mut xs = Vec::with_capacity(n);
    let mut es = Vec::with_capacity(n);
    let mut ls = Vec::with_capacity(n);
    for _ in 0..n {
        let z = DVector::from_fn(5, |_, _| StandardNormal.sample(&mut rng));
        let v = &mean + &chol * z;
        let draw: Vec<_> = terms
            .iter()
            .enumerate()
            .map(|(i, t)| CoefficientEstimate {
                value: v[i],
                ..t.clone()
            })
            .collect();
        let md = StabilityModel {
            coefficients: FittedCoefficients::new(2.0, &draw, &Correlation::default()),
            ..m.clone()
        };
        xs.push(md.xi(a, mach).value);
        es.push(md.cmqs_planar(a, mach).value);
        if let Some(l) = md.limit_cycles(mach).first() {
            ls.push(l.amplitude_rad);
        }
    }
    let sd = |v: &[f64]| {
        let mu = v.iter().sum::<f64>() / v.len() as f64;
        (v.iter().map(|x| (x - mu).powi(2)).sum::<f64>() / (v.len() - 1) as f64).sqrt()
    };
    let checks = [
        ("ξ(10°)", sd(&xs), m.xi(a, mach).sigma.unwrap()),
        (
            "C_mqs,eff(10°)",
            sd(&es),
            m.cmqs_planar(a, mach).sigma.unwrap(),
        ),
        ("A*", sd(&ls), lc0[0].sigma_rad.unwrap()),
    ];
    for (what, mc, dm) in checks {
        println!(
            "{what}: Monte Carlo σ {mc:.5e}, delta method {dm:.5e}, ratio {:.4}",
            mc / dm
        );
        assert!((mc / dm - 1.0).abs() < 0.05, "{what}: {mc} vs {dm}");
    }
    assert!(ls.len() as f64 > 0.99 * n as f64);
}

// ---------- theory vs 6-DoF ----------

struct Capsule {
    body: BodyProperties,
    aero: AeroModel,
    atmosphere: Atmosphere,
}

impl Capsule {
    fn ctx(&self) -> FlightContext {
        // With gravity: the amplitude equation neglects it, so the flights start fast (≥ 1500 m/s,
        // under 0.6 s of flight: the path turns by < 0.5°).
        FlightContext::new(&self.body, &self.atmosphere, 9.80665)
    }

    fn stability(&self) -> StabilityModel {
        let terms: Vec<_> = self
            .aero
            .terms
            .iter()
            .map(|t| est(t.coefficient, t.alpha_power, t.mach_power, t.value, None))
            .collect();
        StabilityModel {
            coefficients: FittedCoefficients::new(
                self.aero.mach_ref,
                &terms,
                &Correlation::default(),
            ),
            body: StabilityBody {
                mass_kg: self.body.mass_kg,
                diameter_m: self.body.diameter_m,
                iyy_kg_m2: self.body.iyy_kg_m2,
            },
            density_kg_m3: self.ctx().density_kg_m3,
            about_rad: None,
        }
    }
}

fn term(c: Coefficient, a: u32, v: f64) -> Term {
    Term {
        coefficient: c,
        alpha_power: a,
        mach_power: 0,
        alpha_form: Default::default(),
        value: v,
    }
}

/// A capsule with Mach-independent coefficients, destabilising damping at small amplitude and
/// stabilising at large: `C_mqs = c0 + c2 α_t²`.
fn capsule(c0: f64, c2: f64) -> Capsule {
    let body = BodyProperties {
        mass_kg: 0.3,
        diameter_m: 0.05,
        ixx_kg_m2: 4.0e-5,
        iyy_kg_m2: 3.75e-5,
        izz_kg_m2: 3.75e-5,
        products_kg_m2: [0.0; 3],
        xcg_m: None,
    };
    Capsule {
        body,
        aero: AeroModel {
            mach_ref: 2.0,
            terms: vec![
                term(Coefficient::CA, 0, 0.5),
                term(Coefficient::CN, 1, 1.0),
                term(Coefficient::Cm, 1, -0.3),
                term(Coefficient::Cmqs, 0, c0),
                term(Coefficient::Cmqs, 2, c2),
            ],
            tables: vec![],
            mach_limits: None,
        },
        atmosphere: Atmosphere::dry_air(101_325.0, 293.15),
    }
}

/// Fly a planar (pitch-only, non-rolling) motion from amplitude `a0_deg` for `t_s` seconds; the
/// 6-DoF α_t peaks and the predicted envelope at their distances.
fn fly(c: &Capsule, v0: f64, a0_deg: f64, t_s: f64, n: usize) -> Vec<(f64, f64, f64)> {
    let ctx = c.ctx();
    let y0 = InitialStateFile {
        t_s: 0.0,
        x_m: 0.0,
        y_m: 0.0,
        z_m: 0.0,
        vx_m_s: v0,
        vy_m_s: 0.0,
        vz_m_s: 0.0,
        pitch_deg: a0_deg,
        yaw_deg: 0.0,
        roll_deg: 0.0,
        p_rad_s: 0.0,
        q_rad_s: 0.0,
        r_rad_s: 0.0,
        twist_calibres: None,
    }
    .state_vector();
    let flight = sample_flight(&ctx, &c.aero, 0.0, y0, &time_grid(0.0, t_s, n)).unwrap();
    let env = envelope(&flight.samples);
    let first = env.peaks[0];
    let pred =
        c.stability()
            .predicted_envelope_along(&flight.samples, first.t_s, first.alpha_t_rad);
    env.peaks
        .iter()
        .map(|p| {
            let j = pred.partition_point(|q| q.0 < p.x_m).min(pred.len() - 1);
            let (x0, _, a0) = pred[j.saturating_sub(1)];
            let (x1, _, a1) = pred[j];
            let f = if x1 > x0 {
                (p.x_m - x0) / (x1 - x0)
            } else {
                0.0
            };
            (p.x_m, p.alpha_t_rad, a0 + f * (a1 - a0))
        })
        .collect()
}

/// Theory vs 6-DoF: the envelope predicted from the true coefficients stays within 10 % of the
/// 6-DoF peaks while the amplitude grows from 2° to past 15° (the acceptance).
#[test]
fn predicted_envelope_follows_the_6dof_peaks() {
    // ξ0 = 2·0.5 − 1.0 + 10·0.5 = 5, A* = 25°: growth 2° → ~20° over ~400 m.
    let k = 0.3 * 0.05 * 0.05 / (2.0 * 3.75e-5);
    let a_star = f64::to_radians(25.0);
    let c2 = -4.0 * 5.0 / (k * a_star * a_star);
    let c = capsule(0.5, c2);
    let peaks = fly(&c, 1500.0, 2.0, 0.45, 40_000);
    let mut worst: f64 = 0.0;
    let last = peaks.last().unwrap();
    for (_, six, pred) in &peaks {
        worst = worst.max((pred / six - 1.0).abs());
    }
    println!(
        "{} peaks, {:.2}° → {:.2}° over {:.0} m; worst |predicted/6-DoF − 1| = {:.2} %",
        peaks.len(),
        peaks[0].1.to_degrees(),
        last.1.to_degrees(),
        last.0,
        100.0 * worst
    );
    assert!(
        last.1.to_degrees() > 15.0,
        "the amplitude reached {}",
        last.1.to_degrees()
    );
    assert!(worst < 0.10);
}

/// A long flight with Mach-independent coefficients settles within 5 % of the predicted stable
/// limit cycle, started below and above it.
#[test]
fn long_flight_settles_on_the_limit_cycle() {
    let k = 0.3 * 0.05 * 0.05 / (2.0 * 3.75e-5);
    let a_star = f64::to_radians(10.0);
    let c2 = -4.0 * 5.0 / (k * a_star * a_star);
    let c = capsule(0.5, c2);
    let lc = c.stability().limit_cycles(2.0);
    assert_eq!(lc.len(), 1);
    assert!(lc[0].stable);
    let want = lc[0].amplitude_rad;
    for a0 in [3.0, 20.0] {
        let peaks = fly(&c, 2000.0, a0, 0.6, 60_000);
        let tail = &peaks[peaks.len() - 10..];
        let settled = tail.iter().map(|p| p.1).sum::<f64>() / tail.len() as f64;
        println!(
            "from {a0}° (first peak {:.2}°, at 100 m {:.2}°): {} peaks over {:.0} m, last 10 peaks {:.3}° (limit cycle {:.3}°), {:+.2} %",
            peaks[0].1.to_degrees(),
            peaks.iter().find(|p| p.0 > 100.0).unwrap().1.to_degrees(),
            peaks.len(),
            peaks.last().unwrap().0,
            settled.to_degrees(),
            want.to_degrees(),
            100.0 * (settled / want - 1.0)
        );
        assert!((settled / want - 1.0).abs() < 0.05);
    }
}
