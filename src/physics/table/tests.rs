use super::*;
use num_dual::Dual64;

fn grid(interpolation: Interpolation, mach: Vec<f64>) -> TableGrid {
    TableGrid::new(
        Coefficient::Cmqs,
        vec![0.0, 2.0, 4.0, 6.0, 8.0, 10.0, 12.0, 14.0, 16.0, 25.0],
        mach,
        interpolation,
    )
    .unwrap()
}

/// The Genesis transcription at Mach 2.5 (`tests/data/aero-tables/genesis-60deg-cmqs.csv`), and at
/// 3.0 for a Mach axis.
const GENESIS_M25: [f64; 10] = [
    0.72, 0.68, 0.53, 0.28, -0.08, -0.25, -0.22, -0.08, -0.07, -0.07,
];
const GENESIS_M30: [f64; 10] = [
    0.61, 0.57, 0.42, 0.18, -0.2, -0.35, -0.33, -0.2, -0.18, -0.18,
];

fn rad(deg: f64) -> f64 {
    deg.to_radians()
}

#[test]
fn both_interpolants_pass_through_the_knots_and_clamp_outside() {
    for interp in [Interpolation::Linear, Interpolation::Cubic] {
        let t = Table::new(Arc::new(grid(interp, vec![])), GENESIS_M25.to_vec());
        for (k, a) in t.grid.alpha_deg.iter().enumerate() {
            assert!((t.evaluate(rad(*a), 2.5) - GENESIS_M25[k]).abs() < 1e-12);
        }
        assert_eq!(t.evaluate(rad(40.0), 2.5), GENESIS_M25[9]);
        assert_eq!(t.evaluate(-0.01, 2.5), GENESIS_M25[0]);
    }
    let lin = Table::new(
        Arc::new(grid(Interpolation::Linear, vec![])),
        GENESIS_M25.to_vec(),
    );
    assert!((lin.evaluate(rad(5.0), 2.5) - 0.5 * (0.53 + 0.28)).abs() < 1e-12);
}

#[test]
fn weights_are_the_interpolant_as_a_linear_functional() {
    let mut values = GENESIS_M25.to_vec();
    values.extend(GENESIS_M30);
    for interp in [Interpolation::Linear, Interpolation::Cubic] {
        for mach_axis in [vec![], vec![2.5, 3.0]] {
            let g = Arc::new(grid(interp, mach_axis.clone()));
            let v = values[..g.n_knots()].to_vec();
            let t = Table::new(g.clone(), v.clone());
            for i in 0..200 {
                let a = -1.0 + 0.137 * i as f64;
                let m = 2.3 + 0.004 * i as f64;
                let w = g.weights(a, m);
                let by_weights: f64 = w.iter().zip(&v).map(|(w, c)| w * c).sum();
                let direct = t.evaluate(rad(a), m);
                assert!(
                    (by_weights - direct).abs() < 1e-12,
                    "{interp:?} α {a} M {m}"
                );
                // A constant table stays constant: the weights sum to 1.
                assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-12);
            }
        }
    }
}

#[test]
fn the_spline_is_twice_continuously_differentiable_and_smooth_at_zero() {
    let g = Arc::new(grid(Interpolation::Cubic, vec![]));
    let t = Table::new(g.clone(), GENESIS_M25.to_vec());
    let f = |a: f64| t.evaluate(rad(a), 2.5);
    // Second differences either side of each interior knot (step 1e-3 deg): equal to O(h).
    let h = 1e-3;
    for a in &g.alpha_deg[1..g.n_alpha() - 1] {
        let left = (f(a - 2.0 * h) - 2.0 * f(a - h) + f(*a)) / (h * h);
        let right = (f(*a) - 2.0 * f(a + h) + f(a + 2.0 * h)) / (h * h);
        let scale = left.abs().max(right.abs()).max(1e-3);
        assert!(
            (left - right).abs() < 0.02 * scale + 1e-3,
            "at {a}: {left} vs {right}"
        );
    }
    // A scalar coefficient (Cmqs) is even: zero slope at 0°; every table is flat at its last
    // knot, so that its constant extension is C¹.
    let slope0 = (f(h) - f(0.0)) / h;
    assert!(slope0.abs() < 1e-3, "slope at 0°: {slope0}");
    let last = g.alpha_deg[g.n_alpha() - 1];
    let slope_end = (f(last) - f(last - h)) / h;
    assert!(
        slope_end.abs() < 1e-3,
        "slope at the last knot: {slope_end}"
    );
    // A directional one (Cm) is odd: natural (zero curvature) at 0°, its slope kept.
    let gm = Arc::new(
        TableGrid::new(
            Coefficient::Cm,
            g.alpha_deg.clone(),
            vec![],
            Interpolation::Cubic,
        )
        .unwrap(),
    );
    let odd: Vec<f64> = g
        .alpha_deg
        .iter()
        .map(|a| -0.01 * a + 1e-4 * a * a)
        .collect();
    let tm = Table::new(gm, odd);
    let fm = |a: f64| tm.evaluate(rad(a), 2.5);
    let curvature0 = (fm(0.0) - 2.0 * fm(h) + fm(2.0 * h)) / (h * h);
    assert!(curvature0.abs() < 1e-3, "natural end at 0°: {curvature0}");
    assert!(((fm(h) - fm(0.0)) / h).abs() > 1e-3);
}

#[test]
fn dual_numbers_give_the_slope_in_alpha_and_in_the_knots() {
    let g = Arc::new(grid(Interpolation::Cubic, vec![2.5, 3.0]));
    let mut values = GENESIS_M25.to_vec();
    values.extend(GENESIS_M30);
    let t = Table::new(g.clone(), values.clone());
    let (a, m) = (rad(9.3), 2.8);
    let d = Table::<Dual64>::new(g.clone(), values.iter().map(|v| Dual64::from(*v)).collect())
        .evaluate(Dual64::new(a, 1.0), Dual64::from(m));
    let eps = 1e-7;
    let fd = (t.evaluate(a + eps, m) - t.evaluate(a - eps, m)) / (2.0 * eps);
    assert!(
        (d.eps - fd).abs() < 1e-6 * fd.abs().max(1.0),
        "{} vs {fd}",
        d.eps
    );
    // ∂/∂c_k is the weight w_k.
    let w = g.weights(9.3, m);
    for k in [3, 5, 14] {
        let lifted: Vec<Dual64> = values
            .iter()
            .enumerate()
            .map(|(j, v)| Dual64::new(*v, if j == k { 1.0 } else { 0.0 }))
            .collect();
        let dk = Table::new(g.clone(), lifted).evaluate(Dual64::from(a), Dual64::from(m));
        assert!((dk.eps - w[k]).abs() < 1e-12);
    }
}

#[test]
fn bad_grids_are_refused_with_the_field() {
    let bad = |a: Vec<f64>, m: Vec<f64>| {
        TableGrid::new(Coefficient::Cm, a, m, Interpolation::Linear).unwrap_err()
    };
    assert!(bad(vec![0.0, 4.0, 4.0], vec![]).starts_with("alpha_deg[2]"));
    assert!(bad(vec![0.0, 190.0], vec![]).starts_with("alpha_deg[1]"));
    assert!(bad(vec![-1.0, 5.0], vec![]).starts_with("alpha_deg[0]"));
    assert!(bad(vec![5.0], vec![]).starts_with("alpha_deg"));
    assert!(bad(vec![0.0, 5.0], vec![2.0]).starts_with("mach"));
    assert!(bad(vec![0.0, 5.0], vec![3.0, 2.0]).starts_with("mach[1]"));
    assert!(bad(vec![0.0, f64::NAN], vec![]).starts_with("alpha_deg[1]"));
}

#[test]
fn knot_keys_resolve_to_the_grid() {
    let g = grid(Interpolation::Linear, vec![2.0, 2.5]);
    assert_eq!(g.knot_index(milli(10.0), Some(milli(2.5))), Some(10 + 5));
    assert_eq!(g.knot_index(milli(10.0), None), None);
    assert_eq!(g.knot_index(milli(11.0), Some(milli(2.5))), None);
    assert_eq!(milli_text(milli(2.5)), "2.5");
    assert_eq!(milli_text(milli(10.0)), "10");
    assert_eq!(milli_text(milli(10.125)), "10.125");
}
