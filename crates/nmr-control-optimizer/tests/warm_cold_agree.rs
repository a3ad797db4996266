//! Warm and cold solves of one problem agree. The pair in `tests/warm_cold/` is two consecutive solves of
//! the example's conflict scenario (a Panda tool held between a floor and a ceiling, both recoveries
//! blocked, dumped with `Controller::to_problem`): the controller's naming solve (the two recovery slacks
//! fixed at 0) and the next cycle's tableau. Warm-started from the first, the native solver returned a
//! different point of the second than a cold solve, by far more than its tolerance, with every row held
//! and the objective equal to rounding (the slack costs, 1e4, dominate the objective; the rows'
//! multipliers are about 1e9, so the joint part is fixed only through their difference).

mod common;

use common::native;
use nmr_control_optimizer::{Problem, Solution, Solver, Status};

fn read(name: &str) -> Problem {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/warm_cold");
    Problem::from_json_file(dir.join(name)).unwrap()
}

#[test]
#[ignore = "known defect (issue 16): the warm start from the naming solve reaches another point"]
fn warm_from_the_naming_solve_agrees_with_cold() {
    let (naming, next) = (
        read("conflict_naming_solve.json"),
        read("conflict_next_cycle.json"),
    );
    let mut warm = Solver::new(native()).unwrap();
    let mut sol = Solution::default();
    warm.solve(naming.as_ref(), &mut sol).unwrap();
    warm.solve(next.as_ref(), &mut sol).unwrap();
    let cold = next.solve_with(&native()).unwrap();
    assert_eq!(
        (sol.status, cold.status),
        (Status::Optimal, Status::Optimal)
    );
    let n = next.num_columns();
    let dx = (0..n)
        .map(|j| (sol.x[j] - cold.x[j]).abs())
        .fold(0.0, f64::max);
    assert!(dx <= 1e-9, "warm and cold differ by {dx:e}");
}
