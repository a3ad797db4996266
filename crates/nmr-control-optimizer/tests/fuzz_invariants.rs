//! The fuzz targets' invariant (`nmr_control_optimizer::audit`) on the seed corpus in `fuzz/corpus` and on a
//! few thousand deterministic mutations of it, so that CI (stable, no libFuzzer) runs the same check in
//! seconds: parsing never panics; each backend's answer is an error or passes the audit (Optimal: every row
//! held, the objective finite; x never NaN). Inputs the fuzzer found that broke it are kept here as tests.

use std::path::PathBuf;

use nmr_control_optimizer::audit::{
    audit, audit_objective, check_problem_bytes, check_problem_text, problem_from_bytes,
};
use nmr_control_optimizer::{BackendKind, Settings};

/// Both audits on each backend's answer.
fn audit_both(bytes: &[u8]) {
    let p = problem_from_bytes(bytes).unwrap();
    for backend in [BackendKind::ActiveSet, BackendKind::Clarabel] {
        let settings = Settings {
            backend,
            ..Settings::default()
        };
        let s = p.solve_with(&settings).unwrap();
        audit(p.as_ref(), &s).unwrap_or_else(|e| panic!("{backend:?}: {e}"));
        audit_objective(p.as_ref(), &s).unwrap_or_else(|e| panic!("{backend:?}: {e}"));
    }
}

/// splitmix64.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

fn corpus(target: &str) -> Vec<Vec<u8>> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../fuzz/corpus")
        .join(target);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| {
            panic!(
                "the seed corpus {} is part of the repository: {e}",
                dir.display()
            )
        })
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    assert!(!files.is_empty(), "empty seed corpus {}", dir.display());
    files.iter().map(|f| std::fs::read(f).unwrap()).collect()
}

/// Numbers a mutation writes into a problem file.
const NUMBERS: [&str; 18] = [
    "0", "1", "-1", "1e155", "-1e155", "1e-200", "1e-310", "1e308", "-1e308", "1e300", "1e-300",
    "2.5", "null", "[]", "[1]", "\"abc\"", "1e400", "-0",
];

/// One deterministic mutation of a problem file: replace a number by another, delete or duplicate a span,
/// or flip a byte.
fn mutate(text: &[u8], rng: &mut Rng) -> Vec<u8> {
    let mut t = text.to_vec();
    for _ in 0..1 + rng.below(3) {
        if t.is_empty() {
            break;
        }
        let at = rng.below(t.len());
        match rng.below(4) {
            0 => {
                // The number (or token) at `at`, replaced.
                let start = (0..=at)
                    .rev()
                    .find(|&i| !(t[i].is_ascii_alphanumeric() || b".-+".contains(&t[i])))
                    .map_or(0, |i| i + 1);
                let end = (at..t.len())
                    .find(|&i| !(t[i].is_ascii_alphanumeric() || b".-+".contains(&t[i])))
                    .unwrap_or(t.len());
                let with = NUMBERS[rng.below(NUMBERS.len())].as_bytes();
                t.splice(start..end.max(start), with.iter().copied());
            }
            1 => {
                let end = (at + 1 + rng.below(8)).min(t.len());
                t.drain(at..end);
            }
            2 => {
                let end = (at + 1 + rng.below(16)).min(t.len());
                let span: Vec<u8> = t[at..end].to_vec();
                t.splice(at..at, span);
            }
            _ => t[at] = b"[],{}:0123456789e-.\"n"[rng.below(21)],
        }
    }
    t
}

fn check_text(bytes: &[u8]) {
    if let Ok(text) = std::str::from_utf8(bytes)
        && let Err(e) = check_problem_text(text)
    {
        panic!("invariant broken: {e}\ninput: {text}");
    }
}

#[test]
fn seed_corpus_of_problem_files_keeps_the_invariant() {
    for seed in corpus("problem_file") {
        check_text(&seed);
    }
}

#[test]
fn mutated_problem_files_keep_the_invariant() {
    let seeds = corpus("problem_file");
    let mut rng = Rng(0x5EED);
    for _ in 0..3000 {
        let seed = &seeds[rng.below(seeds.len())];
        check_text(&mutate(seed, &mut rng));
    }
}

#[test]
fn problems_from_bytes_keep_the_invariant() {
    for seed in corpus("problem_bytes") {
        check_problem_bytes(&seed).unwrap();
    }
    let mut rng = Rng(0xB17E5);
    for _ in 0..3000 {
        let len = 1 + rng.below(60);
        // Mostly ordinary values, an extreme one in about one byte of eight.
        let bytes: Vec<u8> = (0..len)
            .map(|_| {
                let r = rng.next();
                if r.is_multiple_of(8) {
                    0xF0 | (r >> 8) as u8
                } else {
                    ((r >> 8) % 0xF0) as u8
                }
            })
            .collect();
        if let Err(e) = check_problem_bytes(&bytes) {
            panic!("invariant broken: {e}\ninput: {bytes:?}");
        }
    }
}

/// Found by the `problem_bytes` target: C with a column scaled by 1e155 next to ordinary ones. The native
/// solver reported `Optimal` with x1 = 3e-155 (the row 1e155 x1 - 1e-6 x2 then costs 9.2) and an objective
/// of 17.3 where ||C x - d||^2 = 31.9 at its x; its rows held, so the row check alone let it through. An
/// entry of C beyond the safe range now sends the problem to the equilibrated re-solve.
#[test]
fn found_c_column_at_1e155_next_to_ordinary_ones() {
    let bytes = [
        173u8, 176, 104, 250, 249, 160, 2, 129, 131, 29, 120, 77, 212, 210, 27, 58, 102, 2, 76,
        252, 163, 226, 155, 52, 220, 221, 248, 5, 241, 49, 241, 0, 0, 51, 23, 107, 110, 143,
    ];
    audit_both(&bytes);
}

/// Found by the same target: C = [0, -3.47] (rank one), one inequality and one equality over two
/// variables. The native solver reported `Optimal` with objective 0 where ||C x - d||^2 = 3.80 at its x
/// (x itself was right): C's only row, whose first non-zero is in column 2, went to R's second row by the
/// row-by-row rotations, and the objective read only R's first row (as after Householder reflections, whose
/// non-zero rows are the leading min(rows, n)).
#[test]
fn found_objective_zero_on_rank_one_c_with_an_equality() {
    audit_both(&[
        81, 120, 16, 175, 187, 236, 203, 58, 156, 48, 237, 247, 201, 1, 185, 101, 173, 101, 220,
        19, 66, 46, 170, 125, 154, 119, 227, 212, 232, 212, 193, 240, 174, 241, 165, 25, 236, 0,
        91,
    ]);
}

/// Found by the same target: C = [-1e308, ...]. Clarabel on the equilibrated copy reported objective 0 (the
/// copy's objective underflowed when scaled back); the objective is now evaluated on the original data.
#[test]
fn found_c_at_1e308_objective_scaled_back() {
    audit_both(&[
        34, 254, 150, 181, 180, 28, 255, 227, 110, 188, 184, 135, 38, 57, 190, 213, 58, 230, 47,
        40, 104,
    ]);
}

/// Found by the same target: an equality row whose value at Clarabel's x overflows (violation inf) was
/// accepted by the check (inf <= inf); a residual that is not finite now fails it.
#[test]
fn found_equality_residual_overflow_is_not_optimal() {
    check_problem_bytes(&[
        78, 218, 54, 29, 37, 204, 136, 105, 90, 194, 242, 127, 135, 204, 27, 220, 23, 243, 179,
        254, 78, 76, 182, 233, 73, 111, 100, 67, 250, 10, 81, 25, 223, 100, 195, 71, 136, 244, 122,
        13, 76, 233, 251, 249, 242, 234, 157, 11, 223, 115, 219, 118, 187, 252, 11,
    ])
    .unwrap();
}

/// Found by the mutations: a row of 1e-200 entries with a subnormal in d; the native solver called x = 0
/// optimal (the row violated). Every Optimal answer's rows are now evaluated.
#[test]
fn found_tiny_row_with_subnormal_d() {
    check_problem_text(
        r#"{"C": [[1, 0], [0, 1]], "d": [0, 1e-310], "A": [[1e-200, 1e-200]], "b": [1e-200]}"#,
    )
    .unwrap();
    check_problem_text(
        r#"{"C": [[1, 0], [0, 1]], "d": [0, 0], "A": [[1e-200, 1e-200]], "b": [1e-20]}"#,
    )
    .unwrap();
}

/// Found by the `controller_cycle` target: a row with entries near 1e308 has a 2-norm that overflows, and
/// the audit's tolerance 1e-7 (||a|| + |b|) + 1e-9 ||a|| ||x||_inf was then inf * 0 = NaN at x = 0, so a row
/// that holds was reported violated. Each row is now scaled by its largest entry first: the tolerance is
/// finite, a row that holds passes and one that is violated is still caught, in the problem's units.
#[test]
fn found_row_norm_overflow_gives_a_defined_tolerance() {
    use faer::{Col, Mat};
    use nmr_control_optimizer::audit::AuditFailure;
    use nmr_control_optimizer::{Problem, Solution, Status};

    let p = Problem::new(Mat::identity(2, 2), Col::zeros(2))
        .with_inequalities(Mat::from_fn(1, 2, |_, _| 1e308), Col::zeros(1));
    let at = |x: [f64; 2]| Solution {
        status: Status::Optimal,
        x: Col::from_fn(2, |j| x[j]),
        objective: x[0] * x[0] + x[1] * x[1],
        ..Solution::default()
    };
    // 1e308 (x0 + x1) >= 0 holds at these points (at [1, 1] the row's value itself overflows).
    for x in [[0.0, 0.0], [1.0, -1.0], [1.0, 1.0], [1e-300, 0.0]] {
        audit(p.as_ref(), &at(x)).unwrap_or_else(|e| panic!("x = {x:?}: {e}"));
    }
    // And is violated at these: reported with a finite tolerance.
    for x in [[-1.0, 0.0], [-1e-6, 0.0]] {
        match audit(p.as_ref(), &at(x)) {
            Err(AuditFailure::Violated {
                kind: "inequality",
                index: 0,
                violation,
                allowed,
            }) => {
                assert!(violation > allowed, "x = {x:?}: {violation} <= {allowed}");
                assert!(allowed.is_finite(), "x = {x:?}: tolerance {allowed}");
            }
            other => panic!("x = {x:?}: expected the row violated, got {other:?}"),
        }
    }
    // An equality whose 2-norm overflows, holding at x = [0.5, 0.5].
    let q = Problem::new(Mat::identity(2, 2), Col::zeros(2))
        .with_equalities(Mat::from_fn(1, 2, |_, _| 1e308), Col::full(1, 1e308));
    audit(q.as_ref(), &at([0.5, 0.5])).unwrap();
    assert!(audit(q.as_ref(), &at([0.0, 0.0])).is_err());
}

/// Found by the `problem_bytes` target's long run: an inequality row [-1e308, -1e308] >= 1e-160 with an
/// equality -1000 x0 + 1e-160 x1 = -1000 and C = [-3.9, -4], d = -4. The native solver reports `Optimal`
/// at the unconstrained optimum x = (1, 0.025), where the row's value is -1.025e308 (it must be >= 0: the
/// answer is x1 = -1). The second input, with bounds, is the row -x0 - 1e308 x1 - 0.9 x2 + 0.5 x3 >=
/// -1e308 (x1 <= 1 to rounding) answered with x1 = 1.47. The front end's answer check let it through: the
/// row's 1-norm overflowed to an infinite allowance. It now weighs the row divided by its largest entry.
/// Inputs: `fuzz/found/problem_bytes/active_set_inequality_at_1e308_ignored*.bin`.
#[test]
fn found_active_set_ignores_an_inequality_at_1e308() {
    check_problem_bytes(&[81, 3, 0, 0, 254, 254, 255, 247, 255, 247]).unwrap();
    check_problem_bytes(&[
        243, 33, 123, 33, 123, 128, 242, 254, 93, 243, 251, 104, 1, 0, 154, 59, 128, 242, 254, 243,
        255, 201, 154, 59, 251, 104, 7, 0, 205, 238, 104, 168, 1, 1, 140, 137, 104, 104, 104, 104,
        104, 0, 104, 104, 255,
    ])
    .unwrap();
}

/// Found by the `problem_bytes` target's long run: four variables, C of entries -4 and -1.43 (one of
/// 1e-310), three inequalities of entries 1e-160, one equality [-4, 1e-160, -1e308, -1e308] x = 1e-160.
/// The Clarabel backend reports `Optimal` with x2 + x3 = -0.24, the equality off by 2.4e307, which the
/// answer check let through for the same overflowed norm. Input:
/// `fuzz/found/problem_bytes/clarabel_equality_at_1e308_violated.bin`.
#[test]
fn found_clarabel_violates_an_equality_at_1e308() {
    check_problem_bytes(&[
        123, 252, 0, 0, 0, 0, 0, 0, 0, 77, 77, 77, 77, 77, 77, 77, 128, 255, 255, 255, 255, 255,
        255, 255, 255, 255, 255, 255, 0, 0, 0, 0, 255, 254, 254, 255, 255, 133, 254, 255, 255, 255,
        247, 247,
    ])
    .unwrap();
}

/// Found when the long run's new corpus met the invariant checks made relative to the data: three inputs
/// (a rank-one C, an inequality right-hand side of 1e155, an equality row [1e300, 1e-160, -4], tiny bounds)
/// on which the debug-build check after an add finds an active constraint not tight (n . x - rhs of
/// -3e141 against a row of norm 1e300). Open: in a debug build the solver's invariant check panics inside
/// the solve; run with `-- --ignored`. Inputs: `fuzz/found/problem_bytes/active_set_not_tight_*.bin`.
#[test]
#[ignore = "open: the active-set debug invariant fires on these inputs"]
fn found_active_constraint_not_tight_at_1e300() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fuzz/found/problem_bytes");
    for name in [
        "active_set_not_tight_21117f7a.bin",
        "active_set_not_tight_9045ac0b.bin",
        "active_set_not_tight_c334929f.bin",
    ] {
        let bytes = std::fs::read(dir.join(name)).unwrap();
        check_problem_bytes(&bytes).unwrap_or_else(|e| panic!("{name}: {e}"));
    }
}
