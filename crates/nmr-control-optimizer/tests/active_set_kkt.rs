//! The active-set solver's contract: KKT conditions, agreement with the reference answers of the development
//! and hard problem sets, warm/cold agreement, and Farkas certificates on infeasible problems.

use std::path::PathBuf;

use faer::{Col, Mat};
use nmr_control_optimizer::{Constraint, Problem, Settings, Solution, Solver, Status};

/// The problem sets, if present (`<workspace>/../shared/problems`).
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
    Some(d)
}

fn json_files(dir: &std::path::Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .collect();
    v.sort();
    v
}

fn expected(path: &std::path::Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["expected"].clone()
}

fn fro(m: &Mat<f64>) -> f64 {
    let mut s = 0.0;
    for j in 0..m.ncols() {
        for i in 0..m.nrows() {
            s += m[(i, j)] * m[(i, j)];
        }
    }
    s.sqrt()
}

fn cnorm(c: &Col<f64>) -> f64 {
    (0..c.nrows()).map(|i| c[i] * c[i]).sum::<f64>().sqrt()
}

/// Checks the KKT conditions of an optimal solution, relative to the data's scale:
/// stationarity C^T (C z - d) = A^T lambda + E^T mu + nu, primal feasibility, dual signs, complementarity.
/// Returns the worst relative residual of each kind.
fn kkt(p: &Problem, sol: &Solution) -> [f64; 4] {
    let n = p.num_vars();
    let z = &sol.x;
    let res = &p.c * z - &p.d;
    let mut st = p.c.transpose() * &res;
    st -= p.a.transpose() * &sol.inequality_multipliers;
    st -= p.e.transpose() * &sol.equality_multipliers;
    st -= &sol.bound_multipliers;
    let scale = fro(&p.c) * (fro(&p.c) * cnorm(z) + cnorm(&p.d))
        + fro(&p.a) * cnorm(&sol.inequality_multipliers)
        + fro(&p.e) * cnorm(&sol.equality_multipliers)
        + cnorm(&sol.bound_multipliers)
        + 1e-300;
    let stationarity = cnorm(&st) / scale;
    let feas = p.as_ref().max_violation(z.as_ref()) / (1.0 + cnorm(z));
    let lmax = (0..sol.inequality_multipliers.nrows())
        .map(|i| sol.inequality_multipliers[i].abs())
        .chain((0..n).map(|j| sol.bound_multipliers[j].abs()))
        .fold(1e-300, f64::max);
    let mut sign: f64 = 0.0;
    let mut comp: f64 = 0.0;
    let az = &p.a * z;
    for i in 0..p.a.nrows() {
        let l = sol.inequality_multipliers[i];
        sign = sign.max(-l / lmax);
        let rn = (0..n)
            .map(|j| p.a[(i, j)].powi(2))
            .sum::<f64>()
            .sqrt()
            .max(1e-300);
        let slack = (az[i] - p.b[i]) / rn;
        comp = comp.max((l / lmax * slack).abs() / (1.0 + cnorm(z)));
    }
    for j in 0..n {
        let nu = sol.bound_multipliers[j];
        if nu > 0.0 {
            comp = comp.max((nu / lmax * (z[j] - p.lower[j])).abs() / (1.0 + cnorm(z)));
        } else if nu < 0.0 {
            comp = comp.max((nu / lmax * (p.upper[j] - z[j])).abs() / (1.0 + cnorm(z)));
        }
    }
    [stationarity, feas, sign, comp]
}

fn assert_kkt(name: &str, p: &Problem, sol: &Solution) {
    let [st, feas, sign, comp] = kkt(p, sol);
    assert!(st <= 1e-8, "{name}: stationarity {st:e}");
    assert!(feas <= 1e-8, "{name}: violation {feas:e}");
    assert!(sign <= 1e-8, "{name}: multiplier sign {sign:e}");
    assert!(comp <= 1e-8, "{name}: complementarity {comp:e}");
}

/// A Farkas certificate: y >= 0 on the listed inequalities and bounds (free on equalities) with
/// y^T [A; E; I; -I] = 0 and y^T rhs > 0. The multipliers are recovered by non-negative least squares on the
/// listed rows (a small dense projected-gradient solve is enough at these sizes).
fn assert_certificate(name: &str, p: &Problem, sol: &Solution) {
    assert!(!sol.conflicting.is_empty(), "{name}: no certificate");
    let n = p.num_vars();
    // Rows (normal, rhs, free sign) of the listed constraints.
    let rows: Vec<(Vec<f64>, f64, bool)> = sol
        .conflicting
        .iter()
        .map(|c| match *c {
            Constraint::Inequality(i) => ((0..n).map(|j| p.a[(i, j)]).collect(), p.b[i], false),
            Constraint::Equality(i) => ((0..n).map(|j| p.e[(i, j)]).collect(), p.f[i], true),
            Constraint::Lower(k) => (
                (0..n).map(|j| if j == k { 1.0 } else { 0.0 }).collect(),
                p.lower[k],
                false,
            ),
            Constraint::Upper(k) => (
                (0..n).map(|j| if j == k { -1.0 } else { 0.0 }).collect(),
                -p.upper[k],
                false,
            ),
        })
        .collect();
    // Normalise rows; then find y minimising ||sum y_i a_i||^2 subject to y^T b = 1 and sign constraints by
    // solving the equivalent problem with the crate itself: min ||M y||^2 s.t. b^T y = 1, y_i >= 0 (not free).
    let k = rows.len();
    let mut m = Mat::zeros(n, k);
    let mut bvec = Mat::zeros(1, k);
    for (c, (a, b, _)) in rows.iter().enumerate() {
        let nr = a.iter().map(|v| v * v).sum::<f64>().sqrt().max(1e-300);
        for j in 0..n {
            m[(j, c)] = a[j] / nr;
        }
        bvec[(0, c)] = *b / nr;
    }
    let lower = Col::from_fn(k, |c| if rows[c].2 { f64::NEG_INFINITY } else { 0.0 });
    let upper = Col::full(k, f64::INFINITY);
    let q = Problem::new(m.clone(), Col::zeros(n))
        .with_equalities(bvec, Col::full(1, 1.0))
        .with_bounds(lower, upper);
    let ys = q.solve().unwrap();
    assert_eq!(
        ys.status,
        Status::Optimal,
        "{name}: certificate has y^T b <= 0 on every admissible y"
    );
    let my = &m * &ys.x;
    let ynorm = cnorm(&ys.x);
    assert!(
        cnorm(&my) <= 1e-8 * ynorm.max(1.0),
        "{name}: certificate y^T A = {:e} (||y|| {ynorm:e})",
        cnorm(&my)
    );
}

#[test]
fn dev_set_status_objective_and_kkt() {
    let Some(dir) = problems_dir() else { return };
    let mut solver = Solver::new(Settings::default()).unwrap();
    let mut sol = Solution::default();
    let mut count = 0;
    for path in json_files(&dir) {
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        let p = Problem::from_json_file(&path).unwrap();
        let exp = expected(&path);
        solver.forget_warm_start();
        solver.solve(p.as_ref(), &mut sol).unwrap();
        for v in 0..sol.x.nrows() {
            assert!(sol.x[v].is_finite(), "{name}: non-finite x");
        }
        match exp["status"].as_str().unwrap() {
            "optimal" => {
                assert_eq!(sol.status, Status::Optimal, "{name}");
                let r = exp["objective"].as_f64().unwrap();
                assert!(
                    (sol.objective - r).abs() <= 1e-7 * r.abs() + 1e-10,
                    "{name}: objective {} vs {r}",
                    sol.objective
                );
                assert_kkt(&name, &p, &sol);
            }
            _ => {
                assert!(sol.status.is_infeasible(), "{name}: {:?}", sol.status);
                assert_certificate(&name, &p, &sol);
            }
        }
        count += 1;
    }
    assert_eq!(count, 59);
}

#[test]
fn hard_set_unique_x_and_min_norm() {
    let Some(dir) = problems_dir() else { return };
    let dir = dir.join("hard");
    let mut solver = Solver::new(Settings::default()).unwrap();
    let mut sol = Solution::default();
    let mut count = 0;
    for path in json_files(&dir) {
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        let p = Problem::from_json_file(&path).unwrap();
        let exp = expected(&path);
        solver.solve(p.as_ref(), &mut sol).unwrap();
        assert_eq!(sol.status, Status::Optimal, "{name}");
        let r = exp["objective"].as_f64().unwrap();
        assert!(
            (sol.objective - r).abs() <= 1e-6 * r.abs() + 1e-9,
            "{name}: objective {} vs {r}",
            sol.objective
        );
        assert!(p.as_ref().max_violation(sol.x.as_ref()) <= 1e-7, "{name}");
        let xr: Vec<f64> = exp["x"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        let tol = exp["x_tol"].as_f64().unwrap();
        let err = (0..xr.len())
            .map(|i| (sol.x[i] - xr[i]).powi(2))
            .sum::<f64>()
            .sqrt()
            / xr.iter().map(|v| v * v).sum::<f64>().sqrt().max(1e-300);
        if exp["x_kind"] == "unique" {
            assert!(err <= tol, "{name}: x rel err {err:e} > {tol:e}");
        }
        count += 1;
    }
    assert_eq!(count, 24);
}

#[test]
fn warm_and_cold_agree_on_perturbed_sequences() {
    let Some(dir) = problems_dir() else { return };
    let mut warm = Solver::new(Settings::default()).unwrap();
    let mut cold = Solver::new(Settings {
        warm_start: false,
        ..Settings::default()
    })
    .unwrap();
    let (mut sw, mut sc) = (Solution::default(), Solution::default());
    for name in [
        "robot_arm7_panda_0",
        "robot_arm7_eq_1",
        "slack_planes_1",
        "robot_dual26_0",
        "degen_singular_arm_1",
        "random_max_1",
    ] {
        let base = Problem::from_json_file(dir.join(format!("{name}.json"))).unwrap();
        for step in 0..6 {
            let mut p = base.clone();
            let t = step as f64 * 1e-3;
            for j in 0..p.c.ncols() {
                for i in 0..p.c.nrows() {
                    p.c[(i, j)] *= 1.0 + t * ((i * 7 + j * 3) % 5) as f64 / 5.0;
                }
                for i in 0..p.a.nrows() {
                    p.a[(i, j)] += t * (((i + 2 * j) % 7) as f64 - 3.0) / 10.0;
                }
            }
            warm.solve(p.as_ref(), &mut sw).unwrap();
            cold.solve(p.as_ref(), &mut sc).unwrap();
            assert_eq!(sw.status, sc.status, "{name} step {step}");
            let scale = 1.0 + sc.objective.abs();
            assert!(
                (sw.objective - sc.objective).abs() <= 1e-9 * scale,
                "{name} step {step}: warm {} cold {}",
                sw.objective,
                sc.objective
            );
            if sw.status == Status::Optimal {
                assert_kkt(name, &p, &sw);
            }
        }
    }
}

#[test]
fn bounds_are_respected_with_correct_multipliers() {
    // min ||x - (2, -3, 0.5)||^2 with -1 <= x <= 1: x = (1, -1, 0.5), nu = (-1, 2, 0)... in the convention
    // C^T (C x - d) = nu: C = I gives nu = x - d = (-1, 2, 0).
    let c = Mat::<f64>::identity(3, 3);
    let d = Col::from_fn(3, |i| [2.0, -3.0, 0.5][i]);
    let p = Problem::new(c, d).with_bounds(Col::full(3, -1.0), Col::full(3, 1.0));
    let s = p.solve().unwrap();
    assert_eq!(s.status, Status::Optimal);
    let want = [1.0, -1.0, 0.5];
    let nu = [-1.0, 2.0, 0.0];
    for j in 0..3 {
        assert!((s.x[j] - want[j]).abs() < 1e-14);
        assert!((s.bound_multipliers[j] - nu[j]).abs() < 1e-13);
    }
    assert!(s.active_set.contains(&Constraint::Upper(0)));
    assert!(s.active_set.contains(&Constraint::Lower(1)));
    assert_kkt("bounds", &p, &s);
}

#[test]
fn no_objective_rows_gives_minimum_norm_feasible_point() {
    // x1 + x2 >= 2: the minimum-norm point is (1, 1).
    let p = Problem::feasibility(2).with_inequalities(Mat::full(1, 2, 1.0), Col::full(1, 2.0));
    let s = p.solve().unwrap();
    assert_eq!(s.status, Status::Optimal);
    assert!((s.x[0] - 1.0).abs() < 1e-12 && (s.x[1] - 1.0).abs() < 1e-12);
}

#[test]
fn contradictory_equalities_give_a_least_squares_compromise() {
    // x0 = 1 and x0 = 3: the compromise is x0 = 2; minimise ||x - (0, 5)||^2 otherwise.
    let e = Mat::from_fn(2, 2, |_, j| if j == 0 { 1.0 } else { 0.0 });
    let f = Col::from_fn(2, |i| [1.0, 3.0][i]);
    let p =
        Problem::new(Mat::identity(2, 2), Col::from_fn(2, |i| [0.0, 5.0][i])).with_equalities(e, f);
    let s = p.solve().unwrap();
    assert_eq!(s.status, Status::ContradictoryEqualities);
    assert!((s.x[0] - 2.0).abs() < 1e-12, "{:?}", s.x);
    assert!((s.x[1] - 5.0).abs() < 1e-12);
    assert!(s.conflicting.contains(&Constraint::Equality(0)));
    assert!(s.conflicting.contains(&Constraint::Equality(1)));
}

#[test]
fn scaled_rows_behave_the_same() {
    let Some(dir) = problems_dir() else { return };
    let base = Problem::from_json_file(dir.join("robot_arm7_iiwa_3.json")).unwrap();
    let s0 = base.solve().unwrap();
    for k in [1e-6, 1e6] {
        let mut p = base.clone();
        for j in 0..p.a.ncols() {
            for i in (0..p.a.nrows()).step_by(2) {
                p.a[(i, j)] *= k;
            }
        }
        for i in (0..p.a.nrows()).step_by(2) {
            p.b[i] *= k;
        }
        let s = p.solve().unwrap();
        assert_eq!(s.status, Status::Optimal);
        assert!((s.objective - s0.objective).abs() <= 1e-9 * s0.objective);
    }
}
