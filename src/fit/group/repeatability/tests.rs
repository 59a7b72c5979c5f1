use super::*;

/// Members of one term with values `y` and variance `v` each.
fn univariate(y: &[f64], v: f64) -> Members {
    Members {
        y: y.iter().map(|&x| DVector::from_element(1, x)).collect(),
        c: y.iter().map(|_| DMatrix::from_element(1, 1, v)).collect(),
    }
}

#[test]
fn equal_variances_give_the_unbiased_moment_estimate() {
    // With equal σ's REML is τ̂² = s² − σ² (s² the sample variance), clamped at 0.
    let y = [1.0, 3.5, -2.0, 0.5, 4.0, -1.0];
    let mean = y.iter().sum::<f64>() / 6.0;
    let s2 = y.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / 5.0;
    let m = univariate(&y, 0.5);
    let r = m.reml().expect("a fit");
    assert!(
        (r.tau2[0] - (s2 - 0.5)).abs() < 1e-8,
        "{} vs {}",
        r.tau2[0],
        s2 - 0.5
    );
    assert!((r.theta[0] - mean).abs() < 1e-12);
    // Covariance of the mean: (σ² + τ²)/n.
    assert!((r.s_inv[(0, 0)] - s2 / 6.0).abs() < 1e-8);
    assert!((r.s_inv_fixed[(0, 0)] - 0.5 / 6.0).abs() < 1e-12);
    // Members closer than their σ: τ̂ = 0, the interval starts at 0.
    let tight = univariate(&[0.1, -0.1, 0.05, 0.0], 1.0);
    let r = tight.reml().unwrap();
    assert_eq!(r.tau2[0], 0.0);
    assert_eq!(tight.tau2_interval(&r, 0)[0], 0.0);
}

#[test]
fn interval_ends_are_where_the_profile_drops_by_the_chi2_point() {
    let y = [1.0, 3.5, -2.0, 0.5, 4.0, -1.0, 2.2, 0.3];
    let m = univariate(&y, 0.3);
    let r = m.reml().unwrap();
    let [lo, hi] = m.tau2_interval(&r, 0);
    assert!(
        lo > 0.0 && lo < r.tau2[0] && hi > r.tau2[0],
        "{lo} {} {hi}",
        r.tau2[0]
    );
    for end in [lo, hi] {
        let drop = 2.0 * (r.loglik - m.profile(&r, 0, end).unwrap());
        assert!((drop - CHI2_1_95).abs() < 1e-3, "drop {drop} at {end}");
    }
}

/// A small deterministic generator (the test needs no distribution quality, only spread).
fn lcg(state: &mut u64) -> f64 {
    *state = state
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    ((*state >> 11) as f64 / (1u64 << 53) as f64) - 0.5
}

#[test]
fn scoring_finds_the_maximum_a_grid_finds() {
    // Two correlated terms, unequal σ's, between-shot scatter in the first only.
    let mut s = 7;
    let n = 9;
    let mut m = Members {
        y: vec![],
        c: vec![],
    };
    for i in 0..n {
        let (s1, s2) = (0.5 + 0.1 * i as f64, 1.0 + 0.05 * i as f64);
        let rho = 0.6;
        let c = DMatrix::from_row_slice(2, 2, &[s1 * s1, rho * s1 * s2, rho * s1 * s2, s2 * s2]);
        m.y.push(DVector::from_vec(vec![
            10.0 * lcg(&mut s) + s1 * lcg(&mut s),
            s2 * lcg(&mut s),
        ]));
        m.c.push(c);
    }
    let r = m.reml().unwrap();
    let mut best = f64::NEG_INFINITY;
    for a in 0..200 {
        for b in 0..200 {
            let t = [a as f64 * 0.1, b as f64 * 0.01];
            best = best.max(m.eval(&t).unwrap().loglik);
        }
    }
    assert!(
        r.loglik >= best - 1e-9,
        "scoring {} below the grid's {best}",
        r.loglik
    );
    assert!(r.tau2[0] > 0.1, "{:?}", r.tau2);
}

#[test]
fn no_member_estimates_no_component() {
    assert!(estimate(&[], &[TermKey::parse("Cm.a1").unwrap()], 2.0, None).is_none());
}

#[test]
fn a_member_at_another_reference_mach_is_re_expressed() {
    // C_A = 1.5 − 0.1 (M − 2.0) + 0.04 (M − 2.0)² at M_ref 2.0 is, at M_ref 2.5,
    // 1.5 − 0.05 + 0.01 = 1.46, slope −0.1 + 2·0.04·0.5 = −0.06, curvature 0.04.
    let key = |s: &str| TermKey::parse(s).unwrap();
    let free = [key("CA.a0"), key("CA.m1"), key("CA.m2")];
    let (a, offset) = reference_shift(&free, &[], 0.5).unwrap();
    let c = &a * DVector::from_vec(vec![1.5, -0.1, 0.04]) + offset;
    for (got, want) in c.iter().zip([1.46, -0.06, 0.04]) {
        assert!((got - want).abs() < 1e-12, "{c}");
    }
    // The curvature held at 0.04: the same values on the free terms, from the offset.
    let (a, offset) = reference_shift(&free[..2], &[(key("CA.m2"), 0.04)], 0.5).unwrap();
    let c = &a * DVector::from_vec(vec![1.5, -0.1]) + offset;
    assert!(
        (c[0] - 1.46).abs() < 1e-12 && (c[1] + 0.06).abs() < 1e-12,
        "{c}"
    );
    // A slope without its intercept cannot be moved: the shift would make one.
    assert_eq!(
        reference_shift(&[key("Cm.a1m1")], &[], 0.5).unwrap_err(),
        "Cm.a1"
    );
}

/// F by forming every block P_im (the definition the closed form expands).
fn fisher_by_blocks(w: &[DMatrix<f64>], b: &[DMatrix<f64>]) -> DMatrix<f64> {
    let k = w[0].nrows();
    let mut fisher = DMatrix::zeros(k, k);
    for i in 0..w.len() {
        for m in 0..w.len() {
            let mut p = -(&b[i] * &w[m]);
            if i == m {
                p += &w[i];
            }
            fisher += 0.5 * p.component_mul(&p);
        }
    }
    fisher
}

#[test]
fn the_closed_form_information_is_the_sum_over_blocks() {
    let mut state = 7_u64;
    let k = 4;
    let w: Vec<DMatrix<f64>> = (0..6)
        .map(|_| {
            let a = DMatrix::from_fn(k, k, |_, _| lcg(&mut state) - 0.5);
            &a * a.transpose() + DMatrix::identity(k, k) * 0.3
        })
        .collect();
    let s: DMatrix<f64> = w.iter().sum();
    let s_inv = s.try_inverse().unwrap();
    let b: Vec<DMatrix<f64>> = w.iter().map(|wi| wi * &s_inv).collect();
    let direct = fisher_by_blocks(&w, &b);
    let closed = fisher_information(&w, &b);
    // Rounding only: both sum the same O(n² k) products of O(1) numbers.
    let scale = direct.amax();
    assert!(
        (&closed - &direct).amax() <= 1e-12 * scale,
        "closed {closed} vs blocks {direct}"
    );
}
