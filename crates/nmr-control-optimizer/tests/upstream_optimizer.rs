//! Upstream's ControlOptimizer test suites, ported with their numbers (cisst nmrConstraintOptimizerTest and
//! the svn branch's GetRefs test): construction, allocation, the block references and a solve. Every numeric
//! case runs on both backends; Clarabel (an interior-point method) is held to 1e-6 where the native solver
//! is held to upstream's tolerance.

mod common;

use common::{backends, dist};
use nmr_control_optimizer::{BlockSize, ControlOptimizer, Status};

#[test]
fn t1_constructor() {
    assert_eq!(ControlOptimizer::new(5).num_vars(), 5);
}

#[test]
fn t2_allocate() {
    let mut opt = ControlOptimizer::new(5);
    opt.reset_indices();
    opt.reserve_space(BlockSize::new(2, 5, 7).with_slacks(1));
    opt.allocate();
    // Upstream: C 3x6, d 3, A 6x6, b 6, E 7x6, f 7. Ours has the same C (2 objective rows + 1 slack-cost row)
    // but A is 5x6: the slack limit is a bound on z (0 <= s <= l), not an extra row of A.
    assert_eq!(opt.objective_matrix().shape(), (3, 6));
    assert_eq!(opt.objective_vector().nrows(), 3);
    assert_eq!(opt.inequality_matrix().shape(), (5, 6));
    assert_eq!(opt.inequality_vector().nrows(), 5);
    assert_eq!(opt.equality_matrix().shape(), (7, 6));
    assert_eq!(opt.equality_vector().nrows(), 7);
    assert_eq!(opt.num_slacks(), 1);

    opt.reset_indices();
    opt.allocate();
    assert_eq!(opt.objective_rows(), 0);
    assert_eq!(opt.inequality_rows(), 0);
    assert_eq!(opt.equality_rows(), 0);
    assert_eq!(opt.slack_index(), 0);

    // Upstream's Allocate(2, 6, 5, 6, 7, 6): C 2x6, A 5x6, E 7x6. Ours sizes by block: 6 columns = 5 vars + 1
    // slack, whose cost row is the second row of C.
    opt.allocate_sizes(BlockSize::new(1, 5, 7).with_slacks(1));
    assert_eq!(opt.objective_matrix().shape(), (2, 6));
    assert_eq!(opt.objective_vector().nrows(), 2);
    assert_eq!(opt.inequality_matrix().shape(), (5, 6));
    assert_eq!(opt.inequality_vector().nrows(), 5);
    assert_eq!(opt.equality_matrix().shape(), (7, 6));
    assert_eq!(opt.equality_vector().nrows(), 7);
}

#[test]
fn t3_set_refs() {
    let size = BlockSize::new(2, 5, 7).with_slacks(1);
    let mut opt = ControlOptimizer::new(5);
    opt.reset_indices();
    opt.reserve_space(size);
    opt.allocate();
    opt.reset_indices();
    let b = opt.block(size).unwrap();
    // Upstream: CRef 2x5, CSlackRef 1x1 (the cost row), dRef 2, ARef 5x5, ASlackRef 1x1 (the limit row),
    // bRef 5, bSlackRef 1, ERef 7x5, fRef 7. Ours: the cost and the limit are one entry each of
    // slack_costs / slack_limits, and every row block has its own slack columns (rows x 1).
    assert_eq!(b.objective.x.shape(), (2, 5));
    assert_eq!(b.objective.slack.shape(), (2, 1));
    assert_eq!(b.objective.rhs.nrows(), 2);
    assert_eq!(b.inequality.x.shape(), (5, 5));
    assert_eq!(b.inequality.slack.shape(), (5, 1));
    assert_eq!(b.inequality.rhs.nrows(), 5);
    assert_eq!(b.equality.x.shape(), (7, 5));
    assert_eq!(b.equality.rhs.nrows(), 7);
    assert_eq!(b.slack_costs.nrows(), 1);
    assert_eq!(b.slack_limits.nrows(), 1);
}

/// Upstream's TestSolve filled through the tableau protocol.
fn t4_tableau(opt: &mut ControlOptimizer) {
    let size = BlockSize::new(2, 2, 1).with_slacks(1);
    opt.reset_indices();
    opt.reserve_space(size);
    opt.allocate();
    opt.reset_indices();
    let mut b = opt.block(size).unwrap();
    b.objective.x[(0, 0)] = 1.0;
    b.objective.x[(1, 1)] = 1.0;
    b.objective.rhs[0] = 1.0;
    b.objective.rhs[1] = 2.0;
    b.inequality.x[(0, 0)] = -1.0;
    b.inequality.x[(0, 1)] = -1.0;
    b.inequality.soften(0, 0);
    b.inequality.rhs[0] = -0.5;
    b.inequality.x[(1, 1)] = 1.0;
    b.equality.x[(0, 1)] = 1.0;
    b.equality.rhs[0] = 2.0;
    b.set_slack(0, 2.0, 1.0);
}

#[test]
fn t4_solve() {
    for (name, settings, tol) in backends() {
        let mut opt = ControlOptimizer::with_settings(2, settings).unwrap();
        t4_tableau(&mut opt);
        let s = opt.solve().unwrap();
        assert_eq!(s.status, Status::Optimal, "{name}");
        assert_eq!(s.x.nrows(), 3, "{name}: x holds [x; s]");
        // Upstream asserts 1e-5; both backends do much better.
        assert!(
            dist(&s.x, &[-1.0, 2.0, 0.5]) < tol.max(1e-9),
            "{name}: {:?}",
            s.x
        );
        // The tableau that was solved is upstream's, with the slack limit as a bound.
        let p = opt.to_problem().unwrap();
        assert_eq!(p.c.shape(), (3, 3));
        assert_eq!(p.c[(2, 2)], 2.0);
        assert_eq!(p.a.shape(), (2, 3));
        assert_eq!((p.a[(0, 2)], p.b[0]), (1.0, -0.5));
        assert_eq!((p.lower[2], p.upper[2]), (0.0, 1.0));
        // Re-solving the same cycle gives the same answer (warm start on the native backend).
        t4_tableau(&mut opt);
        let s = opt.solve().unwrap();
        assert!(
            dist(&s.x, &[-1.0, 2.0, 0.5]) < tol.max(1e-9),
            "{name} again"
        );
    }
}

#[test]
fn svn_get_refs_two_fixtures() {
    let size = BlockSize::new(4, 3, 2).with_slacks(1);
    let mut opt = ControlOptimizer::new(5);
    opt.reset_indices();
    opt.reserve_space(size);
    opt.reserve_space(size);
    opt.allocate();
    opt.reset_indices();
    for (data, slack, vector) in [(1.0, 2.0, 3.0), (4.0, 5.0, 6.0)] {
        let mut b = opt.block(size).unwrap();
        for rows in [&mut b.objective, &mut b.inequality, &mut b.equality] {
            rows.x.fill(data);
            rows.slack.fill(slack);
            rows.rhs.fill(vector);
        }
    }
    // Our C has the two slack-cost rows after all fixture rows (rows 8 and 9, zero costs here).
    let c = opt.objective_matrix();
    assert_eq!(c.shape(), (10, 7));
    let check = |m: faer::MatRef<'_, f64>, v: faer::ColRef<'_, f64>, first: usize, rows: usize| {
        for i in 0..2 * rows {
            let (data, s5, s6, rhs) = if i < first {
                (1.0, 2.0, 0.0, 3.0)
            } else {
                (4.0, 0.0, 5.0, 6.0)
            };
            for j in 0..5 {
                assert_eq!(m[(i, j)], data, "row {i} col {j}");
            }
            assert_eq!((m[(i, 5)], m[(i, 6)], v[i]), (s5, s6, rhs), "row {i}");
        }
    };
    check(c, opt.objective_vector(), 4, 4);
    check(opt.inequality_matrix(), opt.inequality_vector(), 3, 3);
    check(opt.equality_matrix(), opt.equality_vector(), 2, 2);
    assert_eq!(opt.inequality_rows(), 6);
    assert_eq!(opt.equality_rows(), 4);
    for i in 8..10 {
        for j in 0..7 {
            assert_eq!(c[(i, j)], 0.0);
        }
    }
}
