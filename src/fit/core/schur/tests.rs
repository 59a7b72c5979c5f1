//! Tests of the Schur path against the dense one: the step, the covariance, the singular
//! directions, a whole group.

mod tests_support {
    use super::super::*;
    use crate::fit::config::TermKey;
    use crate::fit::core::uncertainty::covariance;

    /// Agreement of the Schur and dense solutions that only rounding separates.
    pub(super) const EXACT_REL: f64 = 1e-9;
    /// Agreement with the dense clarabel QP: both are interior-point solutions to clarabel's
    /// default tolerances (1e-8 on gap and feasibility).
    pub(super) const QP_REL: f64 = 1e-6;

    /// A deterministic pseudo-random stream (xorshift64*), values in [−1, 1).
    pub(super) struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> f64 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            let v = self.0.wrapping_mul(0x2545_f491_4f6c_dd1d);
            (v >> 11) as f64 / (1u64 << 52) as f64 - 1.0
        }
    }

    /// A random arrowhead least-squares problem: `na` shared, `nb` own per block, `blocks`
    /// blocks of `m` rows, columns scaled over decades (as real terms and states are).
    pub(super) fn random_problem(
        na: usize,
        nb: usize,
        blocks: usize,
        m: usize,
    ) -> (Vec<Param>, Linearisation) {
        let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
        let key = TermKey::parse("CN.a1").unwrap();
        let mut params: Vec<Param> = (0..na)
            .map(|k| Param {
                name: format!("a{k}"),
                kind: ParamKind::Aero(key),
                lower: f64::NEG_INFINITY,
                upper: f64::INFINITY,
            })
            .collect();
        let mut lin = Linearisation {
            r: vec![],
            blocks: vec![],
            n_prior: 0,
            records: vec![],
        };
        for b in 0..blocks {
            let mut cols: Vec<usize> = (0..na).collect();
            for index in 0..nb {
                cols.push(params.len());
                params.push(Param {
                    name: format!("s{b}.{index}"),
                    kind: ParamKind::State { block: b, index },
                    lower: f64::NEG_INFINITY,
                    upper: f64::INFINITY,
                });
            }
            let colscale: Vec<f64> = (0..cols.len())
                .map(|c| 10f64.powf(2.0 * rng.next()) * (1.0 + c as f64 * 0.1))
                .collect();
            let j = DMatrix::from_fn(m, cols.len(), |_, c| rng.next() * colscale[c]);
            lin.r.extend((0..m).map(|_| rng.next()));
            lin.blocks.push((cols, j));
        }
        (params, lin)
    }

    pub(super) fn rel_err(a: &[f64], b: &[f64]) -> f64 {
        let scale = b
            .iter()
            .map(|v| v * v)
            .sum::<f64>()
            .sqrt()
            .max(f64::MIN_POSITIVE);
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).powi(2))
            .sum::<f64>()
            .sqrt()
            / scale
    }

    pub(super) fn marquardt_scale(diag: &[f64]) -> Vec<f64> {
        let dmax = diag.iter().copied().fold(0.0, f64::max);
        diag.iter().map(|v| v.max(1e-14 * dmax)).collect()
    }

    /// The exact minimiser of `½dᵀ(H + λD)d + gᵀd` with component `fixed.0` held at `fixed.1`
    /// (the solution of the bounded QP whose only active bound is that one).
    pub(super) fn dense_exact(
        h: &DMatrix<f64>,
        g: &[f64],
        lambda: f64,
        scale: &[f64],
        fixed: Option<(usize, f64)>,
    ) -> Vec<f64> {
        let n = g.len();
        let mut m = h.clone();
        for i in 0..n {
            m[(i, i)] += lambda * scale[i];
        }
        let free: Vec<usize> = (0..n).filter(|&i| fixed.is_none_or(|f| f.0 != i)).collect();
        let mf = DMatrix::from_fn(free.len(), free.len(), |x, y| m[(free[x], free[y])]);
        let rhs = DVector::from_fn(free.len(), |x, _| {
            -g[free[x]] - fixed.map_or(0.0, |(k, v)| m[(free[x], k)] * v)
        });
        let sol = mf.cholesky().unwrap().solve(&rhs);
        let mut d = vec![0.0; n];
        for (x, &i) in free.iter().enumerate() {
            d[i] = sol[x];
        }
        if let Some((k, v)) = fixed {
            d[k] = v;
        }
        d
    }

    /// The dense predicted reduction `−(2gᵀd + dᵀHd)`.
    pub(super) fn dense_pred(h: &DMatrix<f64>, g: &[f64], d: &[f64]) -> f64 {
        let dv = DVector::from_column_slice(d);
        -(2.0 * DVector::from_column_slice(g).dot(&dv) + dv.dot(&(h * &dv)))
    }

    /// Compare the member covariances with the dense one over the same index set, entry by entry
    /// relative to `√(C_ii C_jj)`; returns the largest such difference.
    pub(super) fn compare_covariance(a: &Arrowhead, keep: &[usize], h: &DMatrix<f64>) -> f64 {
        let ac = a.covariance(keep);
        let mut index: Vec<usize> = keep.to_vec();
        index.extend(a.own.iter().flatten());
        index.sort_unstable();
        let dense = covariance(h, &index, 2.0);
        let mut worst = 0.0f64;
        for b in 0..a.own.len() {
            let m = ac.member(b, 2.0);
            for (x, &i) in m.index.iter().enumerate() {
                let xi = dense.index.iter().position(|&k| k == i).unwrap();
                for (y, &j) in m.index.iter().enumerate() {
                    let yj = dense.index.iter().position(|&k| k == j).unwrap();
                    let s = (dense.crb[(xi, xi)] * dense.crb[(yj, yj)]).sqrt();
                    worst = worst.max((m.crb[(x, y)] - dense.crb[(xi, yj)]).abs() / s);
                    worst =
                        worst.max((m.scaled[(x, y)] - dense.scaled[(xi, yj)]).abs() / (2.0 * s));
                }
            }
        }
        println!(
            "condition {:.4e} (dense {:.4e}), worst covariance difference {worst:.2e}",
            ac.condition, dense.condition
        );
        assert_eq!(ac.singular, dense.singular);
        let cond_rel = (ac.condition - dense.condition).abs() / dense.condition;
        assert!(
            cond_rel < 1e-6,
            "condition {} vs dense {}",
            ac.condition,
            dense.condition
        );
        // Same weakest direction (up to sign): the largest components name the same parameters.
        assert_eq!(ac.weakest[0].0, dense.weakest[0].0);
        let dot: f64 = ac
            .weakest
            .iter()
            .map(|&(i, v)| v * dense.weakest.iter().find(|w| w.0 == i).unwrap().1)
            .sum();
        assert!(
            dot.abs() > 1.0 - 1e-6,
            "weakest directions differ: |v·w| = {dot}"
        );
        worst
    }
}

mod dense {
    use super::super::*;
    use super::tests_support::*;

    #[test]
    fn random_arrowhead_step_and_covariance_match_dense() {
        let (mut params, lin) = random_problem(5, 7, 4, 30);
        let a = Arrowhead::from_parts(&params, &[], &lin).unwrap();
        let (h, g) = a.dense();
        let (h2, g2) = lin.normal_equations(params.len());
        assert!((&h - &h2).abs().max() <= 1e-12 * h2.abs().max());
        assert!(rel_err(&g, &g2) < 1e-14);
        let scale = marquardt_scale(&a.diagonal());
        let p = vec![0.0; params.len()];
        for lambda in [1e-10, 1e-3, 1.0] {
            let d = a.step_with(&params, &[], &p, lambda, &scale).unwrap();
            let e = dense_exact(&h, &g, lambda, &scale, None);
            assert!(
                rel_err(&d, &e) < EXACT_REL,
                "λ = {lambda}: {}",
                rel_err(&d, &e)
            );
            let (pa, pd) = (a.predicted_reduction(&d), dense_pred(&h, &g, &d));
            assert!((pa - pd).abs() < EXACT_REL * pd.abs(), "{pa} vs {pd}");
        }
        // An active bound on a shared term: the step stops on it, the rest re-optimised.
        let lambda = 1e-3;
        let free = dense_exact(&h, &g, lambda, &scale, None);
        let k = 2;
        let edge = 0.5 * free[k];
        if edge > 0.0 {
            params[k].upper = edge;
        } else {
            params[k].lower = edge;
        }
        let d = a.step_with(&params, &[], &p, lambda, &scale).unwrap();
        let e = dense_exact(&h, &g, lambda, &scale, Some((k, edge)));
        assert!(rel_err(&d, &e) < QP_REL, "bounded: {}", rel_err(&d, &e));
        // A state bound breaks the exact elimination: refused.
        let mut bounded_state = params.clone();
        let last = bounded_state.len() - 1;
        bounded_state[last].upper = 1.0;
        assert!(Arrowhead::from_parts(&bounded_state, &[], &lin).is_none());

        // Covariance: all shared terms, and with one left out (as at a bound).
        let all: Vec<usize> = a.shared.clone();
        let worst = compare_covariance(&a, &all, &h);
        assert!(worst < EXACT_REL, "covariance: {worst}");
        let some: Vec<usize> = vec![0, 1, 3, 4];
        let worst = compare_covariance(&a, &some, &h);
        assert!(worst < EXACT_REL, "covariance without term 2: {worst}");
    }
}

mod singular_tests {
    use super::super::*;
    use super::tests_support::*;
    use crate::fit::core::uncertainty::covariance;

    /// A state with no influence on the data: singular as in the dense treatment, the same
    /// pseudo-inverse for the rest, and that state named as the weakest direction.
    #[test]
    fn uninfluential_state_is_singular_as_dense() {
        let (params, mut lin) = random_problem(4, 6, 3, 25);
        let dead = lin.blocks[1].0[4 + 2];
        lin.blocks[1].1.column_mut(4 + 2).fill(0.0);
        let a = Arrowhead::from_parts(&params, &[], &lin).unwrap();
        let (h, _) = a.dense();
        let all: Vec<usize> = (0..params.len()).collect();
        let dense = covariance(&h, &all, 1.0);
        let ac = a.covariance(&a.shared);
        assert!(dense.singular && ac.singular);
        assert_eq!(ac.weakest[0].0, dead);
        assert_eq!(dense.weakest[0].0, dead);
        assert!(ac.condition.is_infinite());
        for b in 0..3 {
            let m = ac.member(b, 1.0);
            for (x, &i) in m.index.iter().enumerate() {
                for (y, &j) in m.index.iter().enumerate() {
                    let d = (m.crb[(x, y)] - dense.crb[(i, j)]).abs();
                    let s = (dense.crb[(i, i)] * dense.crb[(j, j)])
                        .sqrt()
                        .max(f64::MIN_POSITIVE);
                    assert!(d <= EXACT_REL * s || d == 0.0, "({i}, {j}): {d:e}");
                }
            }
        }
    }
}

mod group_tests {
    use super::super::*;
    use super::tests_support::*;
    use crate::fit::build::{ProblemSpec, Stage};
    use crate::fit::config::{FitConfig, TermKey};
    use crate::fit::core::normal::NormalEquations;
    use crate::fit::core::solver::qp_step;
    use crate::input::load_shot;
    use crate::physics::FlightContext;
    use crate::simulate::synth::{load_spec, resolve_facility, simulate_shot};
    use crate::simulate::write::write_shot;
    use std::collections::BTreeSet;
    use std::path::PathBuf;

    /// A three-shot group of the bundled capsule campaign (C-01, C-05, C-09), laid out at a start
    /// 3 % off the true terms and at the true initial states.
    fn group_problem() -> (FitProblem, Vec<f64>) {
        let g = group_setup();
        (g.problem, g.p0)
    }

    struct GroupSetup {
        problem: FitProblem,
        p0: Vec<f64>,
        shots: Vec<crate::input::Shot>,
        ctxs: Vec<FlightContext>,
        config: FitConfig,
    }

    fn group_setup() -> GroupSetup {
        let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
        let dir = tempfile::tempdir().unwrap();
        let mut shots = vec![];
        let mut states = vec![];
        for k in [1, 5, 9] {
            let spec =
                load_spec(&root.join(format!("ranges/campaign/specs/C-{k:02}.toml"))).unwrap();
            let facility = resolve_facility(&spec).unwrap();
            let syn = simulate_shot(&spec, &facility).unwrap();
            let written = write_shot(&syn, &spec, &facility, dir.path()).unwrap();
            shots.push(load_shot(&written.shot).unwrap());
            let i = &spec.initial;
            states.push([
                i.x_m,
                i.y_m,
                i.z_m,
                i.vx_m_s,
                i.vy_m_s,
                i.vz_m_s,
                i.roll_deg.to_radians(),
                i.pitch_deg.to_radians(),
                i.yaw_deg.to_radians(),
                i.p_rad_s,
                i.q_rad_s,
                i.r_rad_s,
            ]);
        }
        let config = FitConfig::load(&root.join("ranges/campaign/fit.toml")).unwrap();
        let ctxs: Vec<FlightContext> = shots.iter().map(|s| s.flight_context()).collect();
        // The campaign's true terms (ranges/campaign/specs/C-01.toml), 3 % off.
        let truth = |k: &TermKey| -> f64 {
            let v = match k.key().as_str() {
                "CA.a0" => 1.55,
                "CA.a2" => -1.2,
                "CA.m1" => -0.10,
                "CN.a1" => 0.25,
                "Cm.a1" => -0.12,
                "Cm.a3" => 0.05,
                "Cmqs.a0" => 0.15,
                "Cmqs.a2" => -8.0,
                _ => 0.0,
            };
            1.03 * v
        };
        let refs: Vec<_> = shots.iter().collect();
        let rejected = vec![BTreeSet::new(); shots.len()];
        let lay = ProblemSpec {
            shots: &refs,
            ctxs: &ctxs,
            config: &config,
            mach_ref: 2.5,
        }
        .build(&Stage {
            free_terms: &config.free,
            zero_terms: &[],
            aero_start: &truth,
            states: &states,
            rejected: &rejected,
        });
        GroupSetup {
            problem: lay.problem,
            p0: lay.p0,
            shots,
            ctxs,
            config,
        }
    }

    /// Largest relative difference of the numbers of two JSON values (`elapsed_s` left out, values
    /// below `floor` in magnitude compared absolutely); any other difference is a panic.
    fn json_diff(a: &serde_json::Value, b: &serde_json::Value, path: &str, floor: f64) -> f64 {
        use serde_json::Value;
        match (a, b) {
            (Value::Object(x), Value::Object(y)) => {
                assert_eq!(x.len(), y.len(), "{path}: fields differ");
                x.iter()
                    .filter(|(k, _)| k.as_str() != "elapsed_s")
                    .map(|(k, v)| json_diff(v, &y[k], &format!("{path}.{k}"), floor))
                    .fold(0.0, f64::max)
            }
            (Value::Array(x), Value::Array(y)) => {
                assert_eq!(x.len(), y.len(), "{path}: lengths differ");
                x.iter()
                    .zip(y)
                    .enumerate()
                    .map(|(i, (v, w))| json_diff(v, w, &format!("{path}[{i}]"), floor))
                    .fold(0.0, f64::max)
            }
            (Value::Number(x), Value::Number(y)) => {
                let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
                // Correlations lie in [−1, 1]: compared absolutely (a correlation of 1e-3 has no
                // more relative digits than the covariance it comes from has absolute ones).
                let floor = if path.contains(".correlation") {
                    1.0
                } else {
                    floor
                };
                (x - y).abs() / x.abs().max(y.abs()).max(floor)
            }
            _ => {
                assert_eq!(a, b, "{path}");
                0.0
            }
        }
    }

    /// The group's member results from the Schur covariance equal those from the dense
    /// information matrix (the assembly before the Schur path) at the same solution.
    #[test]
    fn group_members_from_schur_equal_dense_assembly() {
        use crate::fit::assess::{assemble_member, FitLog, Member, Solution, Solved};
        use crate::fit::core::solver::{solve, SolveOptions};
        use crate::fit::result::StartInfo;
        let g = group_setup();
        let run = solve(
            &g.problem,
            g.p0.clone(),
            &SolveOptions::new(30, g.config.settings.chi2_tolerance),
        );
        let schur = Solved::new(&g.problem, &run.p).unwrap();
        let dense = Solved::new_dense(&g.problem, &run.p).unwrap();
        let start = StartInfo {
            method: "test".into(),
            candidates: vec![],
            winner: 0,
            spin: None,
        };
        let mut log = FitLog::default();
        log.push(&run);
        let solution = Solution {
            problem: &g.problem,
            run: &run,
            log: &log,
            start: &start,
            t0: std::time::Instant::now(),
        };
        let no_rejection = BTreeSet::new();
        let mut worst = 0.0f64;
        for b in 0..g.shots.len() {
            let member = |solved: &Solved| {
                let one = Member {
                    shot: &g.shots[b],
                    ctx: &g.ctxs[b],
                    rejected: &no_rejection,
                    block: b,
                };
                let r = assemble_member(&g.config, &solution, &one, Some(solved));
                serde_json::to_value(&r).unwrap()
            };
            // Below 1e-12 (e.g. a zero spin's rounding) numbers are compared absolutely.
            worst = worst.max(json_diff(&member(&schur), &member(&dense), "", 1e-12));
        }
        println!("member results, Schur vs dense assembly: worst relative difference {worst:.1e}");
        assert!(worst < EXACT_REL, "{worst}");
        for k in [3, 8] {
            let (a, b) = (schur.leading(k, 1.3), dense.leading(k, 1.3));
            let d = (&a.crb - &b.crb).abs().max() / b.crb.abs().max();
            assert!(d < EXACT_REL, "leading {k}: {d}");
        }
    }

    #[test]
    fn group_problem_step_and_covariance_match_dense() {
        let (mut problem, p) = group_problem();
        problem.jacobian_tolerance = None;
        let lin = problem.linearise(&p).unwrap();
        let a = Arrowhead::new(&problem, &lin).expect("a group problem is an arrowhead");
        assert_eq!(a.own.len(), 3);
        let (h, g) = lin.normal_equations(problem.n_params());
        let scale = marquardt_scale(&a.diagonal());
        let dense_ne = NormalEquations::Dense {
            h: h.clone(),
            g: g.clone(),
        };
        // Bounds inactive (the campaign config has none): exact.
        for lambda in [1e-10, 1e-3, 1e2] {
            let d = a.step(&problem, &p, lambda, &scale).unwrap();
            let e = dense_exact(&h, &g, lambda, &scale, None);
            let q = qp_step(&problem, &p, &dense_ne, lambda, &scale).unwrap();
            println!(
                "λ = {lambda:e}: |Schur − exact| {:.1e}, |dense QP − exact| {:.1e}",
                rel_err(&d, &e),
                rel_err(&q, &e)
            );
            assert!(
                rel_err(&d, &e) < EXACT_REL,
                "λ = {lambda}: {}",
                rel_err(&d, &e)
            );
            let (pa, pd) = (a.predicted_reduction(&d), dense_pred(&h, &g, &d));
            assert!((pa - pd).abs() < EXACT_REL * pd.abs(), "{pa} vs {pd}");
        }
        // One shared term's bound cuts the step in half: active.
        let lambda = 1e-3;
        let free = dense_exact(&h, &g, lambda, &scale, None);
        let k = (0..a.shared.len())
            .max_by(|&x, &y| (free[x] / p[x]).abs().total_cmp(&(free[y] / p[y]).abs()))
            .unwrap();
        let edge = p[k] + 0.5 * free[k];
        if free[k] > 0.0 {
            problem.params[k].upper = edge;
        } else {
            problem.params[k].lower = edge;
        }
        let d = a.step(&problem, &p, lambda, &scale).unwrap();
        let e = dense_exact(&h, &g, lambda, &scale, Some((k, edge - p[k])));
        let q = qp_step(&problem, &p, &dense_ne, lambda, &scale).unwrap();
        println!(
            "bound on {} active: |Schur − exact| {:.1e}, |dense QP − exact| {:.1e}, |Schur − dense QP| {:.1e}",
            problem.params[k].name,
            rel_err(&d, &e),
            rel_err(&q, &e),
            rel_err(&d, &q)
        );
        assert!(rel_err(&d, &e) < QP_REL, "{}", rel_err(&d, &e));

        // Covariance: all shared terms, and with the bounded one left out.
        let all = a.shared.clone();
        let worst = compare_covariance(&a, &all, &h);
        println!("covariance, all terms: worst relative difference {worst:.1e}");
        assert!(worst < EXACT_REL, "covariance: {worst}");
        let some: Vec<usize> = all.iter().copied().filter(|&i| i != k).collect();
        let worst = compare_covariance(&a, &some, &h);
        println!(
            "covariance, {} held: worst relative difference {worst:.1e}",
            problem.params[k].name
        );
        assert!(worst < EXACT_REL, "covariance: {worst}");
    }
}
