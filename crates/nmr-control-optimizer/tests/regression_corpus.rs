//! Both backends against the regression corpus (`tests/corpus`, written and confirmed by
//! `tools/corpus/generate.py`; `$NMR_PROBLEMS_DIR` points these tests at another folder of the same format):
//! the status (the kind of contradiction too, for the native solver), the objective, every row, x where it
//! is unique, the KKT conditions with the backend's own multipliers, and the Farkas certificate of every
//! contradiction. The tests fail when the corpus is missing.
//!
//! The development sets beside the workspace (`../shared/problems`, `hard/`) are graded the same way by the
//! ignored tests at the end (`cargo test --test regression_corpus -- --ignored`).

mod common;

use common::problem_sets::{
    CORPUS_FAMILIES, ProblemFile, ProblemSet, Tolerances, corpus_in_repository, digits,
    max_violation_of, read_set, relative_x_error,
};
use common::{clarabel, grade_solution, kkt, native};
use nmr_control_optimizer::{Settings, Solution, Solver, Status};

/// The native solver: x to max(1e-9, the file's x_tol) relative, the kind of contradiction exact; the
/// objective and the rows to the development set's standard made 100 times stricter on the objective (the
/// rows are held to the solver's own feasibility tolerance by `native_rows_hold_to_the_feasibility_tolerance`).
const NATIVE: Tolerances = Tolerances {
    objective: 1e-8,
    violation: 1e-7,
    x: 1e-9,
    contradiction_kind: true,
};
const NATIVE_KKT: f64 = 1e-8;

/// Clarabel, an interior-point method: held to its convergence tolerances.
const CLARABEL: Tolerances = Tolerances {
    objective: 1e-6,
    violation: 1e-7,
    x: 1e-4,
    contradiction_kind: false,
};
const CLARABEL_KKT: f64 = 1e-6;

/// Problems on which Clarabel's answer passes but its multipliers do not satisfy the KKT conditions to
/// CLARABEL_KKT (the test checks that they still fail, so that a fixed one leaves this list).
const CLARABEL_KKT_KNOWN: &[&str] = &[
    // Objective rows scaled by 1e6: the multipliers come back with a large one on a row that is not tight.
    "scaled_rows_A1e+00_C1e+06",
];

/// Optimal problems whose answer violates a row by more than ten times the native solver's feasibility
/// tolerance (the test checks that they still do, and that they hold to the development set's 1e-7).
const NATIVE_ROWS_KNOWN: &[&str] = &[];

/// The development set's own grading (its check.py): objective 1e-6 relative, violation 1e-7.
const DEVELOPMENT: Tolerances = Tolerances {
    objective: 1e-6,
    violation: 1e-7,
    x: 1e-8,
    contradiction_kind: false,
};

/// Solves every problem (cold with `Problem::solve_with`, or with one reused [`Solver`] whose sizes change
/// from one problem to the next) and returns the failures, one line each. The KKT conditions are checked
/// to `kkt_tol` except on the problems named in `kkt_known`, where they must fail.
fn failures(
    set: &[ProblemFile],
    settings: &Settings,
    reuse: bool,
    tol: Tolerances,
    kkt_tol: f64,
    kkt_known: &[&str],
) -> Vec<String> {
    let mut solver = Solver::new(settings.clone()).unwrap();
    let mut sol = Solution::default();
    let mut out = vec![];
    for file in set {
        let result = if reuse {
            solver
                .solve(file.problem.as_ref(), &mut sol)
                .map(|()| std::mem::take(&mut sol))
        } else {
            file.problem.solve_with(settings)
        };
        let verdict = match result {
            Ok(s) => {
                let known = kkt_known.contains(&file.name.as_str());
                let v = grade_solution(file, &s, tol, if known { f64::INFINITY } else { kkt_tol })
                    .and_then(|()| match known {
                        true if kkt(&file.problem, &s, kkt_tol).is_ok() => {
                            Err("now meets the KKT tolerance: remove it from the known list".into())
                        }
                        _ => Ok(()),
                    });
                if reuse {
                    sol = s;
                }
                v
            }
            Err(e) => Err(format!("error {e}")),
        };
        if let Err(m) = verdict {
            out.push(format!("{}: {m}", file.name));
        }
    }
    out
}

/// A known list of the repository's corpus (another folder's problems may share names, not answers).
fn known(list: &'static [&'static str]) -> &'static [&'static str] {
    if corpus_in_repository() { list } else { &[] }
}

fn assert_none(what: &str, f: Vec<String>) {
    assert!(
        f.is_empty(),
        "{what}: {} failures:\n{}",
        f.len(),
        f.join("\n")
    );
}

fn warm(mut s: Settings, on: bool) -> Settings {
    s.warm_start = on;
    s
}

#[test]
fn corpus_covers_every_family() {
    let set = read_set(ProblemSet::Corpus);
    if corpus_in_repository() {
        assert!(set.len() >= 70, "{} problems", set.len());
        for family in CORPUS_FAMILIES {
            assert!(
                set.iter().any(|f| f.family == *family),
                "no problem of family {family}"
            );
        }
        let accuracy: Vec<&ProblemFile> = set
            .iter()
            .filter(|f| !f.expected.x_digits.is_empty())
            .collect();
        assert!(accuracy.len() >= 14, "{} accuracy problems", accuracy.len());
        for f in accuracy {
            assert!(f.expected.x_unique, "{}", f.name);
            for s in &f.expected.x_digits {
                let significant = s.chars().filter(char::is_ascii_digit).count();
                assert!(significant >= 30 || s == "0", "{}: {s}", f.name);
            }
        }
        let infeasible = set
            .iter()
            .filter(|f| f.expected.status == "infeasible")
            .count();
        let unique = set.iter().filter(|f| f.expected.x_unique).count();
        assert!(
            infeasible >= 10 && unique >= 40,
            "{infeasible} infeasible, {unique} unique"
        );
    }
}

#[test]
fn native_matches_every_reference() {
    let set = read_set(ProblemSet::Corpus);
    assert_none(
        "native, cold",
        failures(&set, &native(), false, NATIVE, NATIVE_KKT, &[]),
    );
}

#[test]
fn native_solver_reused_across_the_corpus_warm_and_cold() {
    let set = read_set(ProblemSet::Corpus);
    for on in [true, false] {
        let f = failures(&set, &warm(native(), on), true, NATIVE, NATIVE_KKT, &[]);
        assert_none(&format!("native, one solver, warm start {on}"), f);
    }
}

/// The accuracy subset against its 34-digit references: ||x - x_ref|| <= x_tol ||x_ref|| with x_tol =
/// max(1e-8, 1000 cond(C) eps) (a QR-based solver meets it; one that forms C^T C misses it by cond(C)).
#[test]
fn native_accuracy_subset_to_its_34_digit_references() {
    let set = read_set(ProblemSet::Corpus);
    let mut checked = 0;
    for file in set.iter().filter(|f| !f.expected.x_digits.is_empty()) {
        let s = file.problem.solve_with(&native()).unwrap();
        let x: Vec<f64> = (0..s.x.nrows()).map(|i| s.x[i]).collect();
        let err = relative_x_error(&x, &digits(&file.expected));
        assert!(
            err <= file.expected.x_tol,
            "{}: x relative error {err:e} > {:e}",
            file.name,
            file.expected.x_tol
        );
        checked += 1;
    }
    assert!(checked > 0 || !corpus_in_repository());
}

/// Every row of an optimal answer within ten times `Settings::feasibility_tolerance` (normalised by the row's
/// norm), except the known ill-conditioned ones, which must still hold to 1e-7.
#[test]
fn native_rows_hold_to_the_feasibility_tolerance() {
    let set = read_set(ProblemSet::Corpus);
    let settings = native();
    let mut bad = vec![];
    for file in set.iter().filter(|f| f.expected.status == "optimal") {
        let s = file.problem.solve_with(&settings).unwrap();
        assert_eq!(s.status, Status::Optimal, "{}", file.name);
        let x: Vec<f64> = (0..s.x.nrows()).map(|i| s.x[i]).collect();
        let viol = max_violation_of(&file.problem, &x);
        let known = known(NATIVE_ROWS_KNOWN).contains(&file.name.as_str());
        match (viol <= 10.0 * settings.feasibility_tolerance, known) {
            (false, false) => bad.push(format!("{}: violation {viol:e}", file.name)),
            (true, true) => bad.push(format!(
                "{}: now holds, remove it from the known list",
                file.name
            )),
            (false, true) if viol > 1e-7 => bad.push(format!("{}: violation {viol:e}", file.name)),
            _ => {}
        }
    }
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}

#[test]
fn clarabel_matches_every_reference() {
    let set = read_set(ProblemSet::Corpus);
    assert_none(
        "clarabel",
        failures(
            &set,
            &clarabel(),
            false,
            CLARABEL,
            CLARABEL_KKT,
            known(CLARABEL_KKT_KNOWN),
        ),
    );
}

#[test]
fn clarabel_solver_reused_across_the_corpus() {
    let set = read_set(ProblemSet::Corpus);
    assert_none(
        "clarabel, one solver",
        failures(
            &set,
            &clarabel(),
            true,
            CLARABEL,
            CLARABEL_KKT,
            known(CLARABEL_KKT_KNOWN),
        ),
    );
}

#[test]
#[ignore = "needs the development set beside the workspace (../shared/problems)"]
fn native_on_the_development_set() {
    let set = read_set(ProblemSet::Development);
    assert_eq!(set.len(), 59);
    assert_none(
        "native",
        failures(&set, &native(), false, DEVELOPMENT, NATIVE_KKT, &[]),
    );
    for on in [true, false] {
        let f = failures(
            &set,
            &warm(native(), on),
            true,
            DEVELOPMENT,
            NATIVE_KKT,
            &[],
        );
        assert_none(&format!("native, one solver, warm start {on}"), f);
    }
}

#[test]
#[ignore = "needs the development set beside the workspace (../shared/problems)"]
fn clarabel_on_the_development_set() {
    let set = read_set(ProblemSet::Development);
    assert_eq!(set.len(), 59);
    for reuse in [false, true] {
        let f = failures(&set, &clarabel(), reuse, DEVELOPMENT, CLARABEL_KKT, &[]);
        assert_none(&format!("clarabel, reuse {reuse}"), f);
    }
}

/// The hard set's 50-digit references: x graded to its x_tol where unique.
#[test]
#[ignore = "needs the hard set beside the workspace (../shared/problems/hard)"]
fn native_on_the_hard_set() {
    let set = read_set(ProblemSet::Hard);
    assert_eq!(set.len(), 24);
    assert_none(
        "native",
        failures(&set, &native(), false, DEVELOPMENT, NATIVE_KKT, &[]),
    );
}
