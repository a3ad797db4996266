//! The development problem set (`shared/problems` next to the workspace, or `$NMR_PROBLEMS_DIR`), graded as
//! its check.py grades: status, |obj - ref| <= 1e-6 |ref| + 1e-9 and every row's normalised violation
//! <= 1e-7. Skipped (with a note) when the set is not present.

use std::path::PathBuf;

use nmr_control_optimizer::{BackendKind, Problem, Settings, Solution, Solver};

fn problem_dir() -> Option<PathBuf> {
    if let Ok(d) = std::env::var("NMR_PROBLEMS_DIR") {
        return Some(PathBuf::from(d));
    }
    let manifest = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    // The workspace root is two levels up; the set lives beside it (main checkout) or one more level up (a
    // worktree under wt/).
    [
        manifest.join("../../../shared/problems"),
        manifest.join("../../../../shared/problems"),
    ]
    .into_iter()
    .find(|p| p.join("_index.txt").exists())
}

fn grade(backend: BackendKind) -> Vec<String> {
    grade_with(backend, false, true)
}

/// Grades every problem; `reuse` solves them all with one [`Solver`] (sizes change from one problem to the
/// next, as when fixtures come and go), with or without warm start.
fn grade_with(backend: BackendKind, reuse: bool, warm_start: bool) -> Vec<String> {
    let Some(dir) = problem_dir() else {
        eprintln!("development problem set not found: skipped");
        return vec![];
    };
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .collect();
    files.sort();
    assert!(
        files.len() >= 50 || std::env::var("NMR_PROBLEMS_DIR").is_ok(),
        "expected the 59 problems, found {}",
        files.len()
    );
    let settings = Settings {
        backend,
        warm_start,
        ..Settings::default()
    };
    let mut shared = Solver::new(settings.clone()).unwrap();
    let mut failures = vec![];
    for path in files {
        let text = std::fs::read_to_string(&path).unwrap();
        let doc: serde_json::Value = serde_json::from_str(&text).unwrap();
        let p = Problem::from_json_str(&text).unwrap();
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        let s = if reuse {
            let mut out = Solution::default();
            shared.solve(p.as_ref(), &mut out).unwrap();
            out
        } else {
            p.solve_with(&settings).unwrap()
        };
        let expected = doc["expected"]["status"].as_str().unwrap();
        let ok = match expected {
            "infeasible" => {
                if s.status.is_infeasible() {
                    Ok(())
                } else {
                    Err(format!("status {:?}, expected infeasible", s.status))
                }
            }
            _ => {
                let reference = doc["expected"]["objective"].as_f64().unwrap();
                let obj = p.as_ref().objective(s.x.as_ref());
                let viol = p.as_ref().max_violation(s.x.as_ref());
                if !s.status.is_optimal() {
                    Err(format!("status {:?}, expected optimal", s.status))
                } else if (obj - reference).abs() > 1e-6 * reference.abs() + 1e-9 {
                    Err(format!("objective {obj} vs {reference}"))
                } else if viol > 1e-7 {
                    Err(format!("violation {viol:e}"))
                } else {
                    Ok(())
                }
            }
        };
        if let Err(m) = ok {
            failures.push(format!("{name}: {m}"));
        }
    }
    failures
}

#[test]
fn clarabel_passes_the_development_set() {
    let f = grade(BackendKind::Clarabel);
    assert!(f.is_empty(), "{} failures:\n{}", f.len(), f.join("\n"));
}

#[test]
fn native_passes_the_development_set() {
    let f = grade(BackendKind::ActiveSet);
    assert!(f.is_empty(), "{} failures:\n{}", f.len(), f.join("\n"));
}

#[test]
fn native_solver_reused_across_problems_cold() {
    let f = grade_with(BackendKind::ActiveSet, true, false);
    assert!(f.is_empty(), "{} failures:\n{}", f.len(), f.join("\n"));
}

#[test]
fn native_solver_reused_across_problems_warm() {
    let f = grade_with(BackendKind::ActiveSet, true, true);
    assert!(f.is_empty(), "{} failures:\n{}", f.len(), f.join("\n"));
}

#[test]
fn clarabel_solver_reused_across_problems() {
    let f = grade_with(BackendKind::Clarabel, true, false);
    assert!(f.is_empty(), "{} failures:\n{}", f.len(), f.join("\n"));
}
