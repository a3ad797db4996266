//! After the first solve at a given size the active-set solver allocates nothing: a counting global allocator
//! watches repeated solves with slightly changed data.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

mod common;

use common::Rng;
use faer::{Col, Mat};
use nmr_control_optimizer::{Problem, Settings, Solution, Solver, Status};

/// Counts the allocations of the thread that turned counting on (the test harness's own thread may
/// allocate at any time, e.g. to print the test's name, and must not be counted).
struct Counting;

// Per thread, the switch and the count: the tests of this binary run in parallel.
thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static ALLOCS: Cell<usize> = const { Cell::new(0) };
}

fn note() {
    if COUNTING.try_with(|c| c.get()).unwrap_or(false) {
        let _ = ALLOCS.try_with(|n| n.set(n.get() + 1));
    }
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        note();
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        note();
        unsafe { System.realloc(p, l, n) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// A deterministic pseudo-random problem: n variables, rank-deficient when `rank_def`, with inequalities,
/// equalities and bounds, some of them active at the optimum.
fn problem(n: usize, rank_def: bool, t: f64) -> Problem {
    let mut rng = Rng(12345);
    let mut rnd = || rng.uniform(-1.0, 1.0);
    let mc = if rank_def { n - 1 } else { n + 3 };
    let c = Mat::from_fn(mc, n, |_, _| rnd() * (1.0 + t));
    let d = Col::from_fn(mc, |_| 3.0 * rnd());
    let ma = 3 * n;
    let a = Mat::from_fn(ma, n, |_, _| rnd() + t);
    let b = Col::from_fn(ma, |_| 0.3 * rnd() - 0.4);
    let e = Mat::from_fn(2, n, |_, _| rnd());
    let f = Col::from_fn(2, |_| 0.1 * rnd());
    Problem::new(c, d)
        .with_inequalities(a, b)
        .with_equalities(e, f)
        .with_bounds(Col::full(n, -0.7), Col::full(n, 0.7))
}

#[test]
fn repeated_solves_do_not_allocate() {
    for (n, rank_def, warm) in [
        (7, false, true),
        (7, true, true),
        (13, false, false),
        (26, true, false),
    ] {
        let problems: Vec<Problem> = (0..20)
            .map(|k| problem(n, rank_def, k as f64 * 1e-3))
            .collect();
        let settings = Settings {
            warm_start: warm,
            ..Settings::default()
        };
        let mut solver = Solver::new(settings).unwrap();
        let mut sol = Solution::default();
        solver.solve(problems[0].as_ref(), &mut sol).unwrap();
        let before = ALLOCS.with(|n| n.get());
        let mut optimal = 0;
        COUNTING.with(|c| c.set(true));
        for p in &problems {
            solver.solve(p.as_ref(), &mut sol).unwrap();
            optimal += usize::from(sol.status == Status::Optimal);
        }
        COUNTING.with(|c| c.set(false));
        let after = ALLOCS.with(|n| n.get());
        assert_eq!(
            after - before,
            0,
            "n={n} rank_def={rank_def}: {} allocations",
            after - before
        );
        assert_eq!(
            optimal,
            problems.len(),
            "n={n}: the test problems are feasible"
        );
        assert!(
            sol.active_set.len() > 2,
            "n={n}: some inequalities should be active"
        );
    }
}

/// The factor of C is found by one of several paths (the Gram matrix's Cholesky factor, Householder
/// reflections, rotations row by row, and the rank-deficient regularisation on top of either QR), chosen per
/// solve from C's values. A controller's C can move from one to another without changing size, and the
/// solver allocates only when a size grows: after a first solve on the Gram path, solves of the same sizes
/// that take each other path allocate nothing.
#[test]
fn switching_the_factor_path_at_one_size_does_not_allocate() {
    let (n, mc) = (7, 13);
    let mut rng = Rng(777);
    let mut rnd = || rng.uniform(-1.0, 1.0);
    let dense = Mat::from_fn(mc, n, |_, _| rnd());
    // Well conditioned and dense: the Gram path.
    let gram = dense.clone();
    // Two nearly equal columns (kappa about 1e5): Householder.
    let mut householder = dense.clone();
    for i in 0..mc {
        householder[(i, n - 1)] = householder[(i, n - 2)] + 1e-5 * rnd();
    }
    // A sparse 6 x 7 Jacobian (two entries per row) over weak damping rows (one entry each; kappa about 1e4):
    // rotations row by row cost less than Householder reflections here.
    let rotations = Mat::from_fn(mc, n, |i, j| {
        if i < 6 {
            if j == i || j == i + 1 {
                dense[(i, j)]
            } else {
                0.0
            }
        } else if i - 6 == j {
            1e-4
        } else {
            0.0
        }
    });
    // Two equal columns: rank-deficient.
    let mut rank_def = dense.clone();
    for i in 0..mc {
        rank_def[(i, n - 1)] = rank_def[(i, n - 2)];
    }
    let d = Col::from_fn(mc, |_| rnd());
    let with_c = |c: &Mat<f64>| {
        Problem::new(c.clone(), d.clone())
            .with_inequalities(
                Mat::from_fn(3 * n, n, |i, j| ((i * 7 + j * 3) % 11) as f64 / 5.0 - 1.0),
                Col::from_fn(3 * n, |i| -0.3 - 0.01 * i as f64),
            )
            .with_bounds(Col::full(n, -0.7), Col::full(n, 0.7))
    };
    let problems: Vec<Problem> = [&gram, &householder, &rotations, &rank_def, &gram]
        .into_iter()
        .map(with_c)
        .collect();
    let mut solver = Solver::new(Settings::default()).unwrap();
    let mut sol = Solution::default();
    solver.solve(problems[0].as_ref(), &mut sol).unwrap();
    let mut statuses = Vec::with_capacity(problems.len());
    let before = ALLOCS.with(|n| n.get());
    COUNTING.with(|c| c.set(true));
    for p in &problems {
        solver.solve(p.as_ref(), &mut sol).unwrap();
        statuses.push(sol.status);
    }
    COUNTING.with(|c| c.set(false));
    let after = ALLOCS.with(|n| n.get());
    assert_eq!(after - before, 0, "{} allocations", after - before);
    assert!(
        statuses.iter().all(|s| *s == Status::Optimal),
        "{statuses:?}"
    );
}

/// A large dense problem with many rows violated at the objective's optimum runs its iterations in
/// transformed coordinates (with the images of A's rows, n x ma numbers); the same sizes with a bound, or
/// warm-started, run them in the original ones. After a first solve in the original coordinates, solves that
/// move to the transformed ones and back allocate nothing.
#[test]
fn moving_between_coordinate_systems_at_one_size_does_not_allocate() {
    for (n, mc) in [(40, 40), (40, 28)] {
        let mut rng = Rng(4242 + mc as u64);
        let mut rnd = || rng.uniform(-1.0, 1.0);
        let ma = 2 * n;
        let c = Mat::from_fn(mc, n, |_, _| rnd());
        let a = Mat::from_fn(ma, n, |_, _| rnd());
        let w = Col::from_fn(n, |_| 30.0 * rnd());
        let d = Col::from_fn(mc, |i| (0..n).map(|j| c[(i, j)] * w[j]).sum());
        // x = 0 is feasible; about half the rows are violated at the objective's optimum w.
        let b = Col::from_fn(ma, |_| -0.2 - 0.3 * rnd().abs());
        let free = Problem::new(c, d).with_inequalities(a, b);
        let lower = Col::from_fn(n, |j| if j == 0 { -1e300 } else { f64::NEG_INFINITY });
        let bounded = free.clone().with_bounds(lower, Col::full(n, f64::INFINITY));
        let cold = Settings {
            warm_start: false,
            ..Settings::default()
        };
        let mut solvers = [
            Solver::new(cold).unwrap(),
            Solver::new(Settings::default()).unwrap(),
        ];
        let mut sol = Solution::default();
        for solver in &mut solvers {
            solver.solve(bounded.as_ref(), &mut sol).unwrap();
        }
        let mut statuses = Vec::with_capacity(8);
        let before = ALLOCS.with(|n| n.get());
        COUNTING.with(|c| c.set(true));
        for solver in &mut solvers {
            for p in [&free, &bounded, &free, &free] {
                solver.solve(p.as_ref(), &mut sol).unwrap();
                statuses.push((sol.status, sol.iterations));
            }
        }
        COUNTING.with(|c| c.set(false));
        let after = ALLOCS.with(|n| n.get());
        assert_eq!(after - before, 0, "mc={mc}: {} allocations", after - before);
        assert!(
            statuses.iter().all(|s| s.0 == Status::Optimal),
            "{statuses:?}"
        );
        // The cold solves of the free problem: many iterations (the transformed coordinates' case).
        assert!(statuses[0].1 > n / 2, "mc={mc}: {statuses:?}");
    }
}
