//! The native solver on rows of norm near 1e155, where the square of a remainder's norm overflows: the
//! problem a controller cycle produced from a Jacobian with entries near 1e155 (the `controller_cycle` fuzz
//! target's seed 2574), solved by the active-set backend alone, without the front end's re-solve.

use faer::{Col, Mat};
use nmr_control_optimizer::{ActiveSetSolver, Problem, Settings, Solution, Status};

/// The cycle's tableau: 7 joints and one slack, the slack's cost the only objective row (C has rank 1),
/// two rows dominated by an entry near 1e153 and a pair of opposite rows with 1e155.
fn cycle_problem() -> Problem {
    let a: [[f64; 8]; 9] = [
        [
            0.05,
            0.23417257953765167,
            0.4070176241702907,
            -0.03531471732661935,
            0.011457999542229369,
            -0.04336919203479058,
            0.056092927443350864,
            0.0004,
        ],
        [
            -0.12958580649056203,
            0.21056390845101314,
            0.33733055816954,
            -3.3480893320010815e153,
            0.1079780469403514,
            -0.1407235552542957,
            -0.0469623460337309,
            0.0,
        ],
        [
            -0.5445115327419121,
            -0.07509408036367816,
            -0.08198863412541578,
            5.815089182509201e153,
            0.27534771696096355,
            -0.2793890866299819,
            -0.3136898638092195,
            0.0,
        ],
        [
            0.5248981460288396,
            0.05483405813687345,
            0.09606775005722135,
            -0.2,
            -0.27418402380407414,
            0.27986266880292976,
            0.3,
            0.0,
        ],
        [
            -0.5248981460288396,
            -0.05483405813687345,
            -0.09606775005722135,
            0.2,
            0.27418402380407414,
            -0.27986266880292976,
            -0.3,
            0.0,
        ],
        [
            0.35255893797207605,
            0.35,
            -0.23931792172121769,
            -1e155,
            -0.02799038681620508,
            0.0,
            0.2441496910048066,
            0.0,
        ],
        [
            -0.35255893797207605,
            -0.35,
            0.23931792172121769,
            1e155,
            0.02799038681620508,
            -0.0,
            -0.2441496910048066,
            0.0,
        ],
        [
            0.05,
            0.23417257953765167,
            0.4070176241702907,
            -0.03531471732661935,
            0.011457999542229369,
            -0.04336919203479058,
            0.056092927443350864,
            0.0,
        ],
        [
            -0.05,
            -0.23417257953765167,
            -0.4070176241702907,
            0.03531471732661935,
            -0.011457999542229369,
            0.04336919203479058,
            -0.056092927443350864,
            0.0,
        ],
    ];
    let b = [
        0.0004,
        -0.06846616739807333,
        -0.1301259647143389,
        -0.05658032638058333,
        -0.05658032638058333,
        -0.05658032638058333,
        -0.05658032638058333,
        -0.05658032638058333,
        -0.05658032638058333,
    ];
    let c = Mat::from_fn(1, 8, |_, j| if j == 7 { 100.0 } else { 0.0 });
    let lower = Col::from_fn(8, |j| if j == 7 { 0.0 } else { f64::NEG_INFINITY });
    let upper = Col::from_fn(8, |j| if j == 7 { 1.0 } else { f64::INFINITY });
    Problem::new(c, Col::zeros(1))
        .with_inequalities(
            Mat::from_fn(9, 8, |i, j| a[i][j]),
            Col::from_fn(9, |i| b[i]),
        )
        .with_bounds(lower, upper)
}

/// Adding the row of norm 5.8e153 takes the step -s / ||zy||^2 with ||zy|| near 5.8e156: squared, that
/// overflowed, the step was zero, the row joined the active set without being reached, and x left the face
/// (the debug invariant check fired: "active constraint not tight: n . x - rhs = -3.6e149"). Every row
/// must hold at the native solver's answer, to its relative tolerance.
#[test]
fn a_row_of_norm_1e153_is_reached_when_it_is_added() {
    let p = cycle_problem();
    let mut solver = ActiveSetSolver::new();
    let mut out = Solution::default();
    let settings = Settings::default();
    solver.solve(p.as_ref(), &settings, &mut out).unwrap();
    assert_eq!(out.status, Status::Optimal);
    let x = &out.x;
    for i in 0..p.a.nrows() {
        let row = p.a.row(i);
        let big = (0..8).fold(0.0f64, |m, j| m.max(row[j].abs()));
        // a_i . x - b_i, with a_i / big so that neither the product nor the norm overflows.
        let ax = (0..8).map(|j| (row[j] / big) * x[j]).sum::<f64>();
        let scaled_norm = (0..8).map(|j| (row[j] / big).powi(2)).sum::<f64>().sqrt();
        let violation = p.b[i] / big - ax;
        let allowed = 10.0 * settings.feasibility_tolerance * (scaled_norm + p.b[i].abs() / big);
        assert!(
            violation <= allowed,
            "row {i}: violation {violation:e} (scaled by {big:e})"
        );
    }
    // Row 0 (the slack's row) binds: with the slack's cost, x reaches it by the joints alone.
    assert!(x[7].abs() < 1e-12, "slack {}", x[7]);
    assert!(out.objective.is_finite());
}
