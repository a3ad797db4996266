//! The CLI against the shared problem sets (graded by their own Python checkers) and its exit codes.

use std::path::PathBuf;
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_nmr-solve");

fn problems_dir() -> Option<PathBuf> {
    // <workspace root>/../shared/problems, looked up from the crate's ancestors (so that a git worktree
    // nested one level deeper finds it too).
    let manifest = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let Some(d) = manifest
        .ancestors()
        .skip(2)
        .map(|a| a.join("shared/problems"))
        .find(|d| d.is_dir())
    else {
        eprintln!(
            "note: no shared/problems above {}, skipping",
            manifest.display()
        );
        return None;
    };
    if Command::new("python3").arg("--version").output().is_err() {
        eprintln!("note: python3 not found, skipping");
        return None;
    }
    Some(d)
}

fn run_checker(script: PathBuf, dir: PathBuf) -> String {
    let out = Command::new("python3")
        .arg(script)
        .arg(format!("{BIN} {{}}"))
        .arg(dir)
        .output()
        .expect("python3 runs");
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    eprintln!("{text}");
    text
}

#[test]
fn dev_set_passes_check_py() {
    let Some(dir) = problems_dir() else { return };
    let text = run_checker(dir.join("check.py"), dir.clone());
    assert_eq!(text.lines().last(), Some("59 passed, 0 failed"));
}

#[test]
fn hard_set_passes_check_x_py() {
    let Some(dir) = problems_dir() else { return };
    let text = run_checker(dir.join("hard/check_x.py"), dir.join("hard"));
    assert_eq!(text.lines().last(), Some("24 passed, 0 failed"));
}

fn run(file: &std::path::Path, extra: &[&str]) -> (i32, serde_json::Value) {
    let out = Command::new(BIN).arg(file).args(extra).output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let last = stdout.lines().last().expect("a last line");
    (
        out.status.code().unwrap(),
        serde_json::from_str(last).expect("JSON last line"),
    )
}

#[test]
fn exit_codes_and_output() {
    let dir = std::env::temp_dir().join(format!("nmr-solve-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // Optimal: min (x0 - 1)^2 + (x1 - 2)^2 s.t. x0 + x1 <= 2  ->  x = (0.5, 1.5), objective 0.5.
    let ok = dir.join("ok.json");
    std::fs::write(
        &ok,
        r#"{"C": [[1, 0], [0, 1]], "d": [1, 2], "A": [[-1, -1]], "b": [-2]}"#,
    )
    .unwrap();
    let (code, v) = run(&ok, &[]);
    assert_eq!(code, 0);
    assert_eq!(v["status"], "optimal");
    let x: Vec<f64> = v["x"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t.as_f64().unwrap())
        .collect();
    assert!(
        (x[0] - 0.5).abs() < 1e-12 && (x[1] - 1.5).abs() < 1e-12,
        "{x:?}"
    );
    assert!((v["objective"].as_f64().unwrap() - 0.5).abs() < 1e-12);
    // --repeat adds the timings.
    let (code, v) = run(&ok, &["--repeat", "50"]);
    assert_eq!(code, 0);
    assert!(v["us_per_solve"].as_f64().unwrap() > 0.0);
    assert!(v["us_per_solve_warm"].as_f64().unwrap() > 0.0);
    // Infeasible: x0 >= 1 and x0 <= 0.
    let bad = dir.join("infeasible.json");
    std::fs::write(
        &bad,
        r#"{"C": [[1, 0]], "d": [0], "A": [[1, 0], [-1, 0]], "b": [1, 0]}"#,
    )
    .unwrap();
    let (code, v) = run(&bad, &[]);
    assert_eq!(code, 1);
    assert_eq!(v["status"], "infeasible");
    let mut rows: Vec<String> = v["conflicting_rows"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t.as_str().unwrap().to_string())
        .collect();
    rows.sort();
    assert_eq!(rows, vec!["A0".to_string(), "A1".to_string()]);
    // Bad input: ragged rows, missing file, invalid JSON.
    let ragged = dir.join("ragged.json");
    std::fs::write(&ragged, r#"{"C": [[1, 0], [1]], "d": [0, 0]}"#).unwrap();
    for f in [ragged, dir.join("missing.json")] {
        let (code, v) = run(&f, &[]);
        assert_eq!(code, 2);
        assert_eq!(v["status"], "error");
    }
    let junk = dir.join("junk.json");
    std::fs::write(&junk, "not json").unwrap();
    let (code, v) = run(&junk, &[]);
    assert_eq!(code, 2);
    assert_eq!(v["status"], "error");
    let _ = std::fs::remove_dir_all(&dir);
}
