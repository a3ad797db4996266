//! `rust-sequence SEQ.jsonl [--backend active-set|clarabel] [--cold] [--out OUT.json] [--limit N]`
//! `rust-sequence --file FILE --repeat N [--backend active-set|clarabel]`
//!
//! With `--file`: one problem file solved N times cold (warm start forgotten before each solve, outside the
//! timer) and N times warm (the same problem re-solved), each solve timed on its own; prints the medians
//! (`us_cold`, `us_warm`), status, x and iterations. Per-solve medians, like the Python harness's, are robust
//! against the time slicing of a loaded machine (a batch of a thousand solves is not).
//!
//! Reads a JSON-lines file of problems (one problem file object per line, as written by
//! bench/gen_sequence.py), then solves them in order with one [`Solver`] that keeps its workspace, and with it
//! the previous active set (the warm start; `--cold` switches it off and forgets it before every solve).
//! Only the solve is timed (`Instant` around `Solver::solve`; parsing happens before). Prints one JSON summary
//! line (median, p99, p99.9, max and mean microseconds per solve, the worst iteration count, the number of
//! solves that were not optimal; and `us_median_in_place` / `us_p99_in_place`: the same steps solved again,
//! each first copied outside the timer into one reused problem, as a controller's tableau is reused every
//! cycle); `--out` writes every step's status, x and iterations in the format of
//! bench/py_solve.py, for compare.py's agreement check.

use std::time::Instant;

use nmr_control_optimizer::{BackendKind, Problem, Settings, Solution, Solver, Status};

fn status_name(s: Status) -> &'static str {
    match s {
        Status::Optimal => "optimal",
        Status::IterationLimit => "iteration_limit",
        _ => "infeasible",
    }
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    let i = ((p * sorted.len() as f64) as usize).min(sorted.len() - 1);
    sorted[i]
}

fn run() -> Result<(), String> {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let mut take = |flag: &str, has_value: bool| -> Option<String> {
        let i = args.iter().position(|a| a == flag)?;
        let v = if has_value {
            if i + 1 >= args.len() {
                return Some(String::new());
            }
            args.remove(i + 1)
        } else {
            String::from("yes")
        };
        args.remove(i);
        Some(v)
    };
    let backend = match take("--backend", true).as_deref() {
        None | Some("active-set") => BackendKind::ActiveSet,
        Some("clarabel") => BackendKind::Clarabel,
        Some(other) => return Err(format!("unknown backend {other:?}")),
    };
    let cold = take("--cold", false).is_some();
    let out = take("--out", true);
    let limit = match take("--limit", true) {
        Some(v) => Some(v.parse::<usize>().map_err(|e| format!("--limit: {e}"))?),
        None => None,
    };
    if let Some(file) = take("--file", true) {
        let repeat = match take("--repeat", true) {
            Some(v) => v.parse::<usize>().map_err(|e| format!("--repeat: {e}"))?,
            None => 1000,
        }
        .max(1);
        return time_file(&file, repeat, backend);
    }
    let path = match args.as_slice() {
        [p] => p.clone(),
        _ => {
            return Err(
                "usage: rust-sequence SEQ.jsonl [--backend active-set|clarabel] [--cold] [--out OUT.json] [--limit N]"
                    .into(),
            );
        }
    };
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{path}: {e}"))?;
    let mut problems = Vec::new();
    for (i, line) in text.lines().enumerate() {
        if limit.is_some_and(|l| problems.len() >= l) {
            break;
        }
        if line.trim().is_empty() {
            continue;
        }
        problems
            .push(Problem::from_json_str(line).map_err(|e| format!("{path} line {}: {e}", i + 1))?);
    }
    if problems.is_empty() {
        return Err(format!("{path}: no problems"));
    }
    let settings = Settings {
        backend,
        warm_start: !cold,
        ..Settings::default()
    };
    let mut solver = Solver::new(settings.clone()).map_err(|e| e.to_string())?;
    let mut solution = Solution::default();
    let mut times = Vec::with_capacity(problems.len());
    let mut steps = Vec::with_capacity(problems.len());
    let mut worst_iterations = 0;
    let mut not_optimal = 0;
    for p in &problems {
        if cold {
            solver.forget_warm_start();
        }
        let t0 = Instant::now();
        let r = solver.solve(p.as_ref(), &mut solution);
        let dt = t0.elapsed().as_secs_f64() * 1e6;
        r.map_err(|e| e.to_string())?;
        times.push(dt);
        worst_iterations = worst_iterations.max(solution.iterations);
        if solution.status != Status::Optimal {
            not_optimal += 1;
        }
        if out.is_some() {
            let x: Vec<f64> = solution.x.iter().copied().collect();
            steps.push(serde_json::json!({
                "status": status_name(solution.status),
                "x": x,
                "iterations": solution.iterations,
            }));
        }
    }
    let name = match (backend, cold) {
        (BackendKind::Clarabel, _) => "ours-clarabel",
        (_, true) => "ours-cold",
        _ => "ours",
    };
    if let Some(out) = out {
        let doc = serde_json::json!({"solver": name, "steps": steps});
        std::fs::write(&out, doc.to_string()).map_err(|e| format!("{out}: {e}"))?;
    }
    // The same steps again, each copied (outside the timer) into one reused problem first, as a controller's
    // fixtures write every cycle's rows into the same tableau: the solve then reads data that is in cache,
    // as in the loop, instead of one of 10 000 problems spread over 20 MB.
    let mut solver = Solver::new(settings).map_err(|e| e.to_string())?;
    let mut buf = problems[0].clone();
    let mut in_place = Vec::with_capacity(problems.len());
    for p in &problems {
        if cold {
            solver.forget_warm_start();
        }
        copy_into(&mut buf, p);
        let t0 = Instant::now();
        let r = solver.solve(buf.as_ref(), &mut solution);
        let dt = t0.elapsed().as_secs_f64() * 1e6;
        r.map_err(|e| e.to_string())?;
        in_place.push(dt);
    }
    in_place.sort_by(f64::total_cmp);
    let mean = times.iter().sum::<f64>() / times.len() as f64;
    let mut sorted = times.clone();
    sorted.sort_by(f64::total_cmp);
    let summary = serde_json::json!({
        "us_median_in_place": percentile(&in_place, 0.5),
        "us_p99_in_place": percentile(&in_place, 0.99),
        "solver": name,
        "steps": times.len(),
        "us_median": percentile(&sorted, 0.5),
        "us_p99": percentile(&sorted, 0.99),
        "us_p999": percentile(&sorted, 0.999),
        "us_max": sorted[sorted.len() - 1],
        "us_mean": mean,
        "worst_iterations": worst_iterations,
        "not_optimal": not_optimal,
    });
    println!("{summary}");
    Ok(())
}

/// Copies `src` into `dst` in place when the shapes agree (else clones: a shape change reallocates, as the
/// tableau does).
fn copy_into(dst: &mut Problem, src: &Problem) {
    let same = dst.c.shape() == src.c.shape()
        && dst.a.shape() == src.a.shape()
        && dst.e.shape() == src.e.shape();
    if !same {
        *dst = src.clone();
        return;
    }
    dst.c.copy_from(&src.c);
    dst.d.copy_from(&src.d);
    dst.a.copy_from(&src.a);
    dst.b.copy_from(&src.b);
    dst.e.copy_from(&src.e);
    dst.f.copy_from(&src.f);
    dst.lower.copy_from(&src.lower);
    dst.upper.copy_from(&src.upper);
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn time_file(path: &str, repeat: usize, backend: BackendKind) -> Result<(), String> {
    let p = Problem::from_json_file(path).map_err(|e| e.to_string())?;
    let settings = Settings {
        backend,
        ..Settings::default()
    };
    let mut solver = Solver::new(settings).map_err(|e| e.to_string())?;
    let mut solution = Solution::default();
    solver
        .solve(p.as_ref(), &mut solution)
        .map_err(|e| e.to_string())?;
    let mut cold = Vec::with_capacity(repeat);
    for _ in 0..repeat {
        solver.forget_warm_start();
        let t0 = Instant::now();
        let r = solver.solve(p.as_ref(), &mut solution);
        cold.push(t0.elapsed().as_secs_f64() * 1e6);
        r.map_err(|e| e.to_string())?;
    }
    let cold_iterations = solution.iterations;
    let mut warm = Vec::with_capacity(repeat);
    for _ in 0..repeat {
        let t0 = Instant::now();
        let r = solver.solve(p.as_ref(), &mut solution);
        warm.push(t0.elapsed().as_secs_f64() * 1e6);
        r.map_err(|e| e.to_string())?;
    }
    let x: Vec<f64> = solution.x.iter().copied().collect();
    let out = serde_json::json!({
        "file": path,
        "status": status_name(solution.status),
        "x": x,
        "iterations": cold_iterations,
        "iterations_warm": solution.iterations,
        "us_cold": median(cold),
        "us_warm": median(warm),
        "repeat": repeat,
    });
    println!("{out}");
    Ok(())
}

fn main() {
    if let Err(e) = run() {
        eprintln!("rust-sequence: {e}");
        std::process::exit(2);
    }
}
