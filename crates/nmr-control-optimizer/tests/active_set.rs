//! The active-set solver's contract on small cases with known answers (bounds and their multipliers, no
//! objective rows, contradictory equalities) and on corpus problems changed a little at a time (warm and
//! cold starts agree; scaled rows change nothing). The whole corpus is graded in `regression_corpus.rs`.

mod common;

use common::assert_kkt;
use common::problem_sets::{ProblemSet, problem_dir};
use faer::{Col, Mat};
use nmr_control_optimizer::{Constraint, Problem, Settings, Solution, Solver, Status};

#[test]
fn warm_and_cold_agree_on_perturbed_sequences() {
    let dir = problem_dir(ProblemSet::Corpus);
    let mut warm = Solver::new(Settings::default()).unwrap();
    let mut cold = Solver::new(Settings {
        warm_start: false,
        ..Settings::default()
    })
    .unwrap();
    let (mut sw, mut sc) = (Solution::default(), Solution::default());
    for name in [
        "robot_arm7_0",
        "robot_eq_1",
        "slack_planes_1",
        "robot_dual26_0",
        "rankdef_singular_arm_1",
        "random_dense_n40_1",
    ] {
        let base = Problem::from_json_file(dir.join(format!("{name}.json"))).unwrap();
        for step in 0..6 {
            let mut p = base.clone();
            let t = step as f64 * 1e-3;
            for j in 0..p.c.ncols() {
                for i in 0..p.c.nrows() {
                    p.c[(i, j)] *= 1.0 + t * ((i * 7 + j * 3) % 5) as f64 / 5.0;
                }
                for i in 0..p.a.nrows() {
                    p.a[(i, j)] += t * (((i + 2 * j) % 7) as f64 - 3.0) / 10.0;
                }
            }
            warm.solve(p.as_ref(), &mut sw).unwrap();
            cold.solve(p.as_ref(), &mut sc).unwrap();
            assert_eq!(sw.status, sc.status, "{name} step {step}");
            let scale = 1.0 + sc.objective.abs();
            assert!(
                (sw.objective - sc.objective).abs() <= 1e-9 * scale,
                "{name} step {step}: warm {} cold {}",
                sw.objective,
                sc.objective
            );
            if sw.status == Status::Optimal {
                assert_kkt(name, &p, &sw);
            }
        }
    }
}

#[test]
fn bounds_are_respected_with_correct_multipliers() {
    // min ||x - (2, -3, 0.5)||^2 with -1 <= x <= 1: x = (1, -1, 0.5), nu = (-1, 2, 0)... in the convention
    // C^T (C x - d) = nu: C = I gives nu = x - d = (-1, 2, 0).
    let c = Mat::<f64>::identity(3, 3);
    let d = Col::from_fn(3, |i| [2.0, -3.0, 0.5][i]);
    let p = Problem::new(c, d).with_bounds(Col::full(3, -1.0), Col::full(3, 1.0));
    let s = p.solve().unwrap();
    assert_eq!(s.status, Status::Optimal);
    let want = [1.0, -1.0, 0.5];
    let nu = [-1.0, 2.0, 0.0];
    for j in 0..3 {
        assert!((s.x[j] - want[j]).abs() < 1e-14);
        assert!((s.bound_multipliers[j] - nu[j]).abs() < 1e-13);
    }
    assert!(s.active_set.contains(&Constraint::Upper(0)));
    assert!(s.active_set.contains(&Constraint::Lower(1)));
    assert_kkt("bounds", &p, &s);
}

#[test]
fn no_objective_rows_gives_minimum_norm_feasible_point() {
    // x1 + x2 >= 2: the minimum-norm point is (1, 1).
    let p = Problem::feasibility(2).with_inequalities(Mat::full(1, 2, 1.0), Col::full(1, 2.0));
    let s = p.solve().unwrap();
    assert_eq!(s.status, Status::Optimal);
    assert!((s.x[0] - 1.0).abs() < 1e-12 && (s.x[1] - 1.0).abs() < 1e-12);
}

#[test]
fn contradictory_equalities_give_a_least_squares_compromise() {
    // x0 = 1 and x0 = 3: the compromise is x0 = 2; minimise ||x - (0, 5)||^2 otherwise.
    let e = Mat::from_fn(2, 2, |_, j| if j == 0 { 1.0 } else { 0.0 });
    let f = Col::from_fn(2, |i| [1.0, 3.0][i]);
    let p =
        Problem::new(Mat::identity(2, 2), Col::from_fn(2, |i| [0.0, 5.0][i])).with_equalities(e, f);
    let s = p.solve().unwrap();
    assert_eq!(s.status, Status::ContradictoryEqualities);
    assert!((s.x[0] - 2.0).abs() < 1e-12, "{:?}", s.x);
    assert!((s.x[1] - 5.0).abs() < 1e-12);
    assert!(s.conflicting.contains(&Constraint::Equality(0)));
    assert!(s.conflicting.contains(&Constraint::Equality(1)));
}

#[test]
fn scaled_rows_behave_the_same() {
    let dir = problem_dir(ProblemSet::Corpus);
    let base = Problem::from_json_file(dir.join("robot_arm7_3.json")).unwrap();
    let s0 = base.solve().unwrap();
    for k in [1e-6, 1e6] {
        let mut p = base.clone();
        for j in 0..p.a.ncols() {
            for i in (0..p.a.nrows()).step_by(2) {
                p.a[(i, j)] *= k;
            }
        }
        for i in (0..p.a.nrows()).step_by(2) {
            p.b[i] *= k;
        }
        let s = p.solve().unwrap();
        assert_eq!(s.status, Status::Optimal);
        assert!((s.objective - s0.objective).abs() <= 1e-9 * s0.objective);
    }
}
