//! Solve times, native active set against Clarabel, cold and warm.
//!
//! Synthetic families of upstream cisst's published timing table, generated deterministically,
//! and the development set's families read from `shared/problems` beside the workspace (or
//! `$NMR_PROBLEMS_DIR`; skipped when absent). "cold": warm start off; "warm": warm start on, alternating
//! between the problem and a copy with C and A perturbed by 1e-3 (a control cycle's change). Clarabel has no
//! warm start and is timed cold. File groups report time per problem (throughput in elements).
//!
//! `cargo bench -p nmr-control-optimizer --bench solve`

use std::path::PathBuf;
use std::time::Duration;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use faer::{Col, Mat};
use nmr_control_optimizer::{BackendKind, Problem, Settings, Solution, Solver};

struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
    fn mat(&mut self, r: usize, c: usize, lo: f64, hi: f64) -> Mat<f64> {
        let mut m = Mat::zeros(r, c);
        for i in 0..r {
            for j in 0..c {
                m[(i, j)] = self.uniform(lo, hi);
            }
        }
        m
    }
    fn col(&mut self, n: usize, lo: f64, hi: f64) -> Col<f64> {
        Col::from_fn(n, |_| self.uniform(lo, hi))
    }
}

/// n = 7, 6 objective rows, 14 bound-style rows (x_j >= -l_j, -x_j >= -l_j) with some active.
fn bounds_family(seed: u64) -> Problem {
    let mut r = Rng(seed);
    let c = r.mat(6, 7, -1.0, 1.0);
    let d = r.col(6, -1.0, 1.0);
    let mut a = Mat::zeros(14, 7);
    let mut b = Col::zeros(14);
    for j in 0..7 {
        let l = r.uniform(0.1, 0.6);
        a[(j, j)] = 1.0;
        a[(7 + j, j)] = -1.0;
        b[j] = -l;
        b[7 + j] = -l;
    }
    Problem::new(c, d).with_inequalities(a, b)
}

/// n = 7, 6 objective rows, 30 dense inequality rows (feasible at 0, some cutting the LS optimum) and one
/// equality.
fn dense_family(seed: u64) -> Problem {
    let mut r = Rng(seed);
    let c = r.mat(6, 7, -1.0, 1.0);
    let d = r.col(6, -2.0, 2.0);
    let a = r.mat(30, 7, -1.0, 1.0);
    let b = r.col(30, -1.0, -0.05);
    let e = r.mat(1, 7, -1.0, 1.0);
    let f = Col::zeros(1);
    Problem::new(c, d)
        .with_inequalities(a, b)
        .with_equalities(e, f)
}

/// n = 13 (7 joints + 6 slacks), 12 objective rows (6 task rows, 6 slack-cost rows), 40 inequality rows (the
/// first 6 softened by the slacks), slacks bounded 0 <= s <= 0.5.
fn slack_family(seed: u64) -> Problem {
    let mut r = Rng(seed);
    let mut c = Mat::zeros(12, 13);
    let task = r.mat(6, 7, -1.0, 1.0);
    for i in 0..6 {
        for j in 0..7 {
            c[(i, j)] = task[(i, j)];
        }
        c[(6 + i, 7 + i)] = r.uniform(1.0, 10.0);
    }
    let mut d = Col::zeros(12);
    for i in 0..6 {
        d[i] = r.uniform(-2.0, 2.0);
    }
    let mut a = Mat::zeros(40, 13);
    let dense = r.mat(40, 7, -1.0, 1.0);
    for i in 0..40 {
        for j in 0..7 {
            a[(i, j)] = dense[(i, j)];
        }
    }
    for i in 0..6 {
        a[(i, 7 + i)] = 1.0;
    }
    let b = Col::from_fn(40, |i| if i < 6 { 0.2 } else { r.uniform(-1.0, -0.05) });
    let lower = Col::from_fn(13, |j| if j < 7 { f64::NEG_INFINITY } else { 0.0 });
    let upper = Col::from_fn(13, |j| if j < 7 { f64::INFINITY } else { 0.5 });
    Problem::new(c, d)
        .with_inequalities(a, b)
        .with_bounds(lower, upper)
}

/// A copy with C and A perturbed by up to 1e-3 (relative to entries of order 1).
fn perturbed(p: &Problem, seed: u64) -> Problem {
    let mut r = Rng(seed);
    let mut q = p.clone();
    for i in 0..q.c.nrows() {
        for j in 0..q.c.ncols() {
            if q.c[(i, j)] != 0.0 {
                q.c[(i, j)] *= 1.0 + r.uniform(-1e-3, 1e-3);
            }
        }
    }
    for i in 0..q.a.nrows() {
        for j in 0..q.a.ncols() {
            if q.a[(i, j)] != 0.0 {
                q.a[(i, j)] *= 1.0 + r.uniform(-1e-3, 1e-3);
            }
        }
    }
    q
}

fn settings(backend: BackendKind, warm: bool) -> Settings {
    Settings {
        backend,
        warm_start: warm,
        ..Settings::default()
    }
}

/// Benches one group of problems: native cold, native warm (alternating with perturbed copies) and
/// Clarabel cold. Time per problem.
fn bench_group(crit: &mut Criterion, name: &str, problems: &[Problem]) {
    if problems.is_empty() {
        return;
    }
    let copies: Vec<Problem> = problems
        .iter()
        .enumerate()
        .map(|(k, p)| perturbed(p, 1000 + k as u64))
        .collect();
    let mut g = crit.benchmark_group(name);
    g.throughput(Throughput::Elements(problems.len() as u64));
    let mut out = Solution::default();

    // One solver per problem in both native groups (as one controller per robot would have), so that cold and
    // warm have the same workspaces in cache: with one shared cold solver against one warm solver per
    // problem, the warm group paid for three workspaces' cache misses and looked slower than cold.
    let mut cold: Vec<Solver> = problems
        .iter()
        .map(|_| Solver::new(settings(BackendKind::ActiveSet, false)).unwrap())
        .collect();
    let mut flip_cold = false;
    g.bench_function(BenchmarkId::new("native", "cold"), |b| {
        b.iter(|| {
            flip_cold = !flip_cold;
            for (k, s) in cold.iter_mut().enumerate() {
                let p = if flip_cold { &copies[k] } else { &problems[k] };
                s.solve(p.as_ref(), &mut out).unwrap();
            }
        })
    });

    // One warm solver per problem, alternating between the problem and its perturbed copy.
    let mut warm: Vec<Solver> = problems
        .iter()
        .map(|p| {
            let mut s = Solver::new(settings(BackendKind::ActiveSet, true)).unwrap();
            s.solve(p.as_ref(), &mut out).unwrap();
            s
        })
        .collect();
    let mut flip = false;
    g.bench_function(BenchmarkId::new("native", "warm"), |b| {
        b.iter(|| {
            flip = !flip;
            for (k, s) in warm.iter_mut().enumerate() {
                let p = if flip { &copies[k] } else { &problems[k] };
                s.solve(p.as_ref(), &mut out).unwrap();
            }
        })
    });

    let mut clarabel = Solver::new(settings(BackendKind::Clarabel, false)).unwrap();
    g.bench_function(BenchmarkId::new("clarabel", "cold"), |b| {
        b.iter(|| {
            for p in problems {
                clarabel.solve(p.as_ref(), &mut out).unwrap();
            }
        })
    });
    g.finish();
}

fn problem_dir() -> Option<PathBuf> {
    if let Ok(d) = std::env::var("NMR_PROBLEMS_DIR") {
        return Some(PathBuf::from(d));
    }
    let manifest = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    [
        manifest.join("../../../shared/problems"),
        manifest.join("../../../../shared/problems"),
    ]
    .into_iter()
    .find(|p| p.join("_index.txt").exists())
}

fn load(dir: &std::path::Path, prefixes: &[&str]) -> Vec<Problem> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|r| r.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    files.sort();
    files
        .into_iter()
        .filter(|p| {
            let name = p
                .file_name()
                .unwrap_or_default()
                .to_string_lossy()
                .to_string();
            name.ends_with(".json") && prefixes.iter().any(|x| name.starts_with(x))
        })
        .filter_map(|p| Problem::from_json_file(&p).ok())
        .collect()
}

fn benches(crit: &mut Criterion) {
    let synth = |f: fn(u64) -> Problem| -> Vec<Problem> { (0..8).map(f).collect() };
    bench_group(crit, "synthetic_n7_14bounds", &synth(bounds_family));
    bench_group(crit, "synthetic_n7_30dense_1eq", &synth(dense_family));
    bench_group(crit, "synthetic_n13_slack_40rows", &synth(slack_family));
    let Some(dir) = problem_dir() else {
        eprintln!("development problem set not found: file-based groups skipped");
        return;
    };
    let groups: [(&str, &[&str]); 7] = [
        (
            "robot",
            &["robot_arm7_panda", "robot_arm7_iiwa", "robot_saturated"],
        ),
        ("robot_eq", &["robot_arm7_eq"]),
        ("slack", &["slack_planes"]),
        ("infeasible", &["infeasible_"]),
        ("rank_deficient", &["degen_singular_arm"]),
        ("robot_dual", &["robot_dual26"]),
        ("random_dense", &["random_max"]),
    ];
    for (name, prefixes) in groups {
        bench_group(crit, &format!("set_{name}"), &load(&dir, prefixes));
    }
}

criterion_group! {
    name = solve;
    config = Criterion::default()
        .sample_size(20)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(1));
    targets = benches
}
criterion_main!(solve);
