//! The tableau protocol: storage reuse and clearing, slacks in equalities, the materialised problem, JSON
//! round trips, protocol errors and constraint-only tableaus.

mod common;

use common::{backends, dist};
use nmr_control_optimizer::{BlockSize, ControlOptimizer, Error, Problem, Status};

fn all_zero(opt: &ControlOptimizer) -> bool {
    let m = [
        opt.objective_matrix(),
        opt.inequality_matrix(),
        opt.equality_matrix(),
    ];
    let v = [
        opt.objective_vector(),
        opt.inequality_vector(),
        opt.equality_vector(),
        opt.slack_costs(),
        opt.slack_limits(),
    ];
    m.iter()
        .all(|m| (0..m.nrows()).all(|i| (0..m.ncols()).all(|j| m[(i, j)] == 0.0)))
        && v.iter().all(|v| (0..v.nrows()).all(|i| v[i] == 0.0))
}

#[test]
fn allocate_reuses_storage_and_clears_every_entry() {
    let size = BlockSize::new(3, 4, 2).with_slacks(2);
    let mut opt = ControlOptimizer::new(4);
    for cycle in 0..3 {
        opt.reset_indices();
        opt.reserve_space(size);
        opt.allocate();
        assert!(all_zero(&opt), "cycle {cycle}: stale values after allocate");
        let ptr = opt.objective_matrix().as_ptr();
        opt.reset_indices();
        let mut b = opt.block(size).unwrap();
        for rows in [&mut b.objective, &mut b.inequality, &mut b.equality] {
            rows.x.fill(7.0);
            rows.slack.fill(-3.0);
            rows.rhs.fill(11.0);
        }
        b.slack_costs.fill(5.0);
        b.slack_limits.fill(9.0);
        // Solving writes the slack-cost rows too; the next allocate must clear them as well.
        let _ = opt.to_problem().unwrap();
        assert!(!all_zero(&opt));
        // Same sizes: same storage (upstream's no-op SetSize, without its stale values).
        opt.reset_indices();
        opt.reserve_space(size);
        opt.allocate();
        assert_eq!(
            opt.objective_matrix().as_ptr(),
            ptr,
            "cycle {cycle}: storage moved"
        );
        assert!(
            all_zero(&opt),
            "cycle {cycle}: stale values after re-allocate"
        );
    }
}

#[test]
fn equality_rows_with_slacks() {
    // x0 = 3 softened by a slack (x0 + s = 3, 0 <= s <= 1) and the objective x0 ~ 0:
    // min x0^2 + (10 s)^2 = x0^2 + 100 (3 - x0)^2 -> x0 = 300/101, s = 3/101 (inside the limit).
    let size = BlockSize::new(1, 0, 1).with_slacks(1);
    for (name, settings, tol) in backends() {
        let mut opt = ControlOptimizer::with_settings(1, settings).unwrap();
        opt.reset_indices();
        opt.reserve_space(size);
        opt.allocate();
        opt.reset_indices();
        let mut b = opt.block(size).unwrap();
        b.objective.x[(0, 0)] = 1.0;
        b.equality.x[(0, 0)] = 1.0;
        b.equality.soften(0, 0);
        b.equality.rhs[0] = 3.0;
        b.set_slack(0, 10.0, 1.0);
        let s = opt.solve().unwrap();
        assert_eq!(s.status, Status::Optimal, "{name}");
        assert!(
            dist(&s.x, &[300.0 / 101.0, 3.0 / 101.0]) < tol,
            "{name}: {:?}",
            s.x
        );
        // A cheaper slack hits its limit: cost 0.1, min x0^2 + 0.01 s^2 wants s near 3 but s <= 1.
        let mut b = {
            opt.reset_indices();
            opt.reserve_space(size);
            opt.allocate();
            opt.reset_indices();
            opt.block(size).unwrap()
        };
        b.objective.x[(0, 0)] = 1.0;
        b.equality.x[(0, 0)] = 1.0;
        b.equality.soften(0, 0);
        b.equality.rhs[0] = 3.0;
        b.set_slack(0, 0.1, 1.0);
        let s = opt.solve().unwrap();
        assert_eq!(s.status, Status::Optimal, "{name}");
        assert!(dist(&s.x, &[2.0, 1.0]) < tol, "{name}: {:?}", s.x);
        assert!(
            s.bound_multipliers[1] < 0.0,
            "{name}: upper slack limit active"
        );
    }
}

#[test]
fn to_problem_materialises_slack_rows_and_bounds() {
    let size = BlockSize::new(2, 1, 0).with_slacks(2);
    let mut opt = ControlOptimizer::new(3);
    opt.reset_indices();
    opt.reserve_space(size);
    opt.allocate();
    opt.reset_indices();
    let mut b = opt.block(size).unwrap();
    b.objective.x[(0, 0)] = 1.0;
    b.set_slack(0, 3.0, 0.5);
    b.set_slack(1, 4.0, f64::INFINITY);
    let p = opt.to_problem().unwrap();
    assert_eq!(p.c.shape(), (4, 5));
    assert_eq!(
        (p.c[(2, 3)], p.c[(3, 4)], p.c[(2, 4)], p.c[(3, 3)]),
        (3.0, 4.0, 0.0, 0.0)
    );
    assert_eq!((p.d[2], p.d[3]), (0.0, 0.0));
    for j in 0..3 {
        assert_eq!((p.lower[j], p.upper[j]), (f64::NEG_INFINITY, f64::INFINITY));
    }
    assert_eq!((p.lower[3], p.upper[3]), (0.0, 0.5));
    assert_eq!((p.lower[4], p.upper[4]), (0.0, f64::INFINITY));
}

fn fill_example(opt: &mut ControlOptimizer) {
    let size = BlockSize::new(3, 3, 1).with_slacks(1);
    opt.reset_indices();
    opt.reserve_space(size);
    opt.allocate();
    opt.reset_indices();
    let mut b = opt.block(size).unwrap();
    let c = [[1.0, 0.2, -0.3], [0.1, 2.0, 0.4], [0.0, -0.5, 1.5]];
    for i in 0..3 {
        for j in 0..3 {
            b.objective.x[(i, j)] = c[i][j];
        }
        b.objective.rhs[i] = [1.0, -2.0, 0.5][i];
    }
    b.inequality.x[(0, 0)] = -1.0;
    b.inequality.rhs[0] = -0.25;
    b.inequality.soften(0, 0);
    b.inequality.x[(1, 1)] = 1.0;
    b.inequality.rhs[1] = -0.5;
    b.inequality.x[(2, 0)] = 1.0;
    b.inequality.x[(2, 2)] = 1.0;
    b.inequality.rhs[2] = 0.3;
    b.equality.x[(0, 2)] = 1.0;
    b.equality.x[(0, 1)] = -1.0;
    b.equality.rhs[0] = 0.1;
    b.set_slack(0, 5.0, 0.2);
}

#[test]
fn dump_to_json_and_load_back() {
    for (name, settings, tol) in backends() {
        let mut opt = ControlOptimizer::with_settings(3, settings.clone()).unwrap();
        fill_example(&mut opt);
        let first = opt.solve().unwrap().clone();
        assert_eq!(first.status, Status::Optimal, "{name}");
        let p = opt.to_problem().unwrap();
        let text = p.to_json_string();
        let back = Problem::from_json_str(&text).unwrap();
        assert_eq!(back, p, "{name}: JSON round trip");
        let mut other = ControlOptimizer::with_settings(1, settings).unwrap();
        other.load_problem(&back).unwrap();
        assert_eq!(other.num_vars(), 4);
        let again = other.solve().unwrap();
        assert_eq!(again.status, Status::Optimal, "{name}");
        assert!(
            dist(&again.x, &(0..4).map(|j| first.x[j]).collect::<Vec<_>>()) < tol,
            "{name}: {:?} vs {:?}",
            again.x,
            first.x
        );
        // The slack limit made it through as a bound and is respected.
        assert!(again.x[3] >= -1e-9 && again.x[3] <= 0.2 + 1e-9, "{name}");
    }
}

#[test]
fn json_file_round_trip() {
    let mut opt = ControlOptimizer::new(3);
    fill_example(&mut opt);
    let p = opt.to_problem().unwrap();
    let path = std::env::temp_dir().join(format!("nmr-tableau-{}.json", std::process::id()));
    p.to_json_file(&path).unwrap();
    let back = Problem::from_json_file(&path).unwrap();
    std::fs::remove_file(&path).ok();
    assert_eq!(back, p);
}

#[test]
fn block_beyond_allocation_is_a_protocol_error() {
    let size = BlockSize::new(2, 1, 1).with_slacks(1);
    let mut opt = ControlOptimizer::new(3);
    opt.reset_indices();
    opt.reserve_space(size);
    opt.allocate();
    opt.reset_indices();
    assert!(opt.block(size).is_ok());
    assert!(matches!(opt.block(size), Err(Error::Protocol(_))));
    // Each kind of overrun on its own.
    for extra in [
        BlockSize::objective(1),
        BlockSize::inequality(1),
        BlockSize::equality(1),
        BlockSize::default().with_slacks(1),
    ] {
        opt.reset_indices();
        assert!(
            matches!(opt.block(size.plus(extra)), Err(Error::Protocol(_))),
            "{extra:?}"
        );
    }
    // Without allocate, nothing can be handed out.
    let mut fresh = ControlOptimizer::new(3);
    fresh.reset_indices();
    assert!(matches!(
        fresh.block(BlockSize::objective(1)),
        Err(Error::Protocol(_))
    ));
}

#[test]
fn constraint_only_tableau_gives_minimum_norm_feasible_point() {
    // x0 + 2 x1 >= 5 and x2 = 1, no objective rows: min ||x|| is (1, 2, 1).
    let size = BlockSize::new(0, 1, 1);
    for (name, settings, tol) in backends() {
        let mut opt = ControlOptimizer::with_settings(3, settings).unwrap();
        opt.reset_indices();
        opt.reserve_space(size);
        opt.allocate();
        opt.reset_indices();
        let mut b = opt.block(size).unwrap();
        b.inequality.x[(0, 0)] = 1.0;
        b.inequality.x[(0, 1)] = 2.0;
        b.inequality.rhs[0] = 5.0;
        b.equality.x[(0, 2)] = 1.0;
        b.equality.rhs[0] = 1.0;
        let s = opt.solve().unwrap();
        assert_eq!(s.status, Status::Optimal, "{name}");
        assert!(dist(&s.x, &[1.0, 2.0, 1.0]) < tol, "{name}: {:?}", s.x);
        assert_eq!(s.objective, 0.0);
    }
}

#[test]
fn negative_slack_limit_and_nan_cost_are_errors() {
    let size = BlockSize::new(1, 1, 0).with_slacks(1);
    let mut opt = ControlOptimizer::new(2);
    opt.reset_indices();
    opt.reserve_space(size);
    opt.allocate();
    opt.reset_indices();
    let mut b = opt.block(size).unwrap();
    b.set_slack(0, 1.0, -1.0);
    assert!(matches!(
        opt.solve(),
        Err(Error::InvalidBounds { index: 2, .. })
    ));
    opt.reset_indices();
    opt.reserve_space(size);
    opt.allocate();
    opt.reset_indices();
    let mut b = opt.block(size).unwrap();
    b.set_slack(0, f64::NAN, 1.0);
    assert!(matches!(
        opt.solve(),
        Err(Error::NonFinite {
            part: nmr_control_optimizer::Part::SlackCosts,
            ..
        })
    ));
}
