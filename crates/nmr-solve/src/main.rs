//! `nmr-solve FILE [--backend active-set|clarabel] [--repeat N]`
//!
//! Reads a problem file (see `nmr_control_optimizer::Problem::from_json_file`), solves it and prints one JSON
//! object as the last line of stdout:
//!
//! ```text
//! {"status": "optimal" | "infeasible" | "iteration_limit" | "numerical_failure" | "error",
//!  "detail": the solver's status name ("OK", "EQ_CONTRADICTION", ...) or the error message,
//!  "x": [...], "objective": ||C x - d||^2, "iterations": active-set changes,
//!  "conflicting_rows": ["A3", "E0", "lower2", "upper5", ...],
//!  "us_per_solve": .., "us_per_solve_warm": ..}            (the last two only with --repeat)
//! ```
//!
//! `conflicting_rows` names the constraints of the Farkas certificate of a contradiction: `A<i>` is row i of
//! A z >= b, `E<i>` row i of E z = f, `lower<j>` / `upper<j>` a bound on z_j. Status "infeasible" covers every
//! kind of contradiction (equalities, inequalities, both); with contradictory equalities only, x is the
//! least-squares compromise. "numerical_failure": the answer cannot be computed in double precision (an
//! optimum or objective beyond the range of doubles, or an answer that failed the solver's final check); x
//! is zero.
//!
//! `--repeat N` sets up once, then solves N times cold (warm start forgotten before each solve) and N times
//! warm (re-solving with the warm start on), and reports the median over batches of microseconds per solve.
//!
//! Exit code: 0 solved (optimal or iteration limit), 1 infeasible, 2 bad input, solver error or numerical
//! failure.

use std::process::ExitCode;
use std::time::Instant;

use clap::{Parser, ValueEnum};
use nmr_control_optimizer::{BackendKind, Constraint, Problem, Settings, Solution, Solver, Status};
use serde_json::{Value, json};

#[derive(Clone, Copy, Debug, ValueEnum)]
enum Backend {
    ActiveSet,
    Clarabel,
}

/// Solve a constrained least-squares problem file: min ||C x - d||^2 s.t. A x >= b, E x = f, bounds.
#[derive(Parser, Debug)]
#[command(version, about)]
struct Args {
    /// The problem file (JSON).
    file: std::path::PathBuf,
    /// The solver backend.
    #[arg(long, value_enum, default_value = "active-set")]
    backend: Backend,
    /// Solve N times and report the median time per solve (cold and warm).
    #[arg(long)]
    repeat: Option<usize>,
}

fn error_line(msg: &str) -> ExitCode {
    eprintln!("nmr-solve: {msg}");
    println!(
        "{}",
        json!({"status": "error", "detail": msg, "x": [], "objective": null, "iterations": 0,
               "conflicting_rows": []})
    );
    ExitCode::from(2)
}

fn constraint_name(c: &Constraint) -> String {
    match c {
        Constraint::Inequality(i) => format!("A{i}"),
        Constraint::Equality(i) => format!("E{i}"),
        Constraint::Lower(j) => format!("lower{j}"),
        Constraint::Upper(j) => format!("upper{j}"),
    }
}

/// Median microseconds per solve over batches of `n` solves in total.
fn time_solves(
    solver: &mut Solver,
    problem: &Problem,
    sol: &mut Solution,
    n: usize,
    cold: bool,
) -> Result<f64, String> {
    let batches = n.clamp(1, 20);
    let per = n.div_ceil(batches).max(1);
    let mut times = Vec::with_capacity(batches);
    let pr = problem.as_ref();
    for _ in 0..batches {
        let t0 = Instant::now();
        for _ in 0..per {
            if cold {
                solver.forget_warm_start();
            }
            solver.solve(pr, sol).map_err(|e| e.to_string())?;
        }
        times.push(t0.elapsed().as_secs_f64() * 1e6 / per as f64);
    }
    times.sort_by(|a, b| a.total_cmp(b));
    Ok(times[times.len() / 2])
}

fn main() -> ExitCode {
    let args = match Args::try_parse() {
        Ok(a) => a,
        Err(e) => {
            if matches!(
                e.kind(),
                clap::error::ErrorKind::DisplayHelp | clap::error::ErrorKind::DisplayVersion
            ) {
                let _ = e.print();
                return ExitCode::SUCCESS;
            }
            let _ = e.print();
            return error_line("bad command line");
        }
    };
    let problem = match Problem::from_json_file(&args.file) {
        Ok(p) => p,
        Err(e) => return error_line(&e.to_string()),
    };
    let settings = Settings {
        backend: match args.backend {
            Backend::ActiveSet => BackendKind::ActiveSet,
            Backend::Clarabel => BackendKind::Clarabel,
        },
        ..Settings::default()
    };
    let mut solver = match Solver::new(settings) {
        Ok(s) => s,
        Err(e) => return error_line(&e.to_string()),
    };
    let mut sol = Solution::default();
    if let Err(e) = solver.solve(problem.as_ref(), &mut sol) {
        return error_line(&e.to_string());
    }
    let mut timing = None;
    if let Some(n) = args.repeat {
        let mut scratch = Solution::default();
        let cold = time_solves(&mut solver, &problem, &mut scratch, n, true);
        // Re-prime the warm start, then time warm solves.
        let warm = solver
            .solve(problem.as_ref(), &mut scratch)
            .map_err(|e| e.to_string())
            .and_then(|_| time_solves(&mut solver, &problem, &mut scratch, n, false));
        match (cold, warm) {
            (Ok(c), Ok(w)) => timing = Some((c, w)),
            (Err(e), _) | (_, Err(e)) => return error_line(&e),
        }
    }
    let status = match sol.status {
        Status::Optimal => "optimal",
        Status::IterationLimit => "iteration_limit",
        s if s.is_infeasible() => "infeasible",
        _ => "numerical_failure",
    };
    let x: Vec<f64> = (0..sol.x.nrows()).map(|i| sol.x[i]).collect();
    let mut out = json!({
        "status": status,
        "detail": sol.status.cisst_name(),
        "x": x,
        "objective": sol.objective,
        "iterations": sol.iterations,
        "conflicting_rows": sol.conflicting.iter().map(constraint_name).collect::<Vec<_>>(),
    });
    if let (Some((c, w)), Value::Object(m)) = (timing, &mut out) {
        m.insert("us_per_solve".into(), json!(c));
        m.insert("us_per_solve_warm".into(), json!(w));
    }
    println!("{out}");
    match sol.status {
        Status::Optimal | Status::IterationLimit => ExitCode::SUCCESS,
        s if s.is_infeasible() => ExitCode::from(1),
        _ => ExitCode::from(2),
    }
}
