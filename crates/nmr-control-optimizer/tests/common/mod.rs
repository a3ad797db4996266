//! Shared test support of the optimizer's tests: the one deterministic PRNG, the two backends' settings,
//! the KKT checks, the Farkas certificate check, and (in `problem_sets`) the problem sets with their
//! references and grading.
#![allow(dead_code)]

pub mod problem_sets;

use faer::{Col, Mat};
use nmr_control_optimizer::{BackendKind, Constraint, Problem, Settings, Solution, Status};
use problem_sets::{ProblemFile, Tolerances};

/// splitmix64: a small deterministic generator (no dependency).
pub struct Rng(pub u64);

impl Rng {
    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        let u = (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        lo + (hi - lo) * u
    }

    /// A matrix with entries uniform in [lo, hi).
    pub fn mat(&mut self, r: usize, c: usize, lo: f64, hi: f64) -> Mat<f64> {
        let mut m = Mat::zeros(r, c);
        for i in 0..r {
            for j in 0..c {
                m[(i, j)] = self.uniform(lo, hi);
            }
        }
        m
    }

    /// A vector with entries uniform in [lo, hi).
    pub fn col(&mut self, n: usize, lo: f64, hi: f64) -> Col<f64> {
        let mut v = Col::zeros(n);
        for i in 0..n {
            v[i] = self.uniform(lo, hi);
        }
        v
    }
}

/// A column from a slice.
pub fn col(v: &[f64]) -> Col<f64> {
    Col::from_fn(v.len(), |i| v[i])
}

/// A matrix from rows.
pub fn mat(rows: &[&[f64]]) -> Mat<f64> {
    let c = rows.first().map_or(0, |r| r.len());
    Mat::from_fn(rows.len(), c, |i, j| rows[i][j])
}

/// Settings selecting the native backend.
pub fn native() -> Settings {
    Settings {
        backend: BackendKind::ActiveSet,
        ..Settings::default()
    }
}

/// Settings selecting Clarabel.
pub fn clarabel() -> Settings {
    Settings {
        backend: BackendKind::Clarabel,
        ..Settings::default()
    }
}

/// Both backends with the tolerance their answers are held to on well-conditioned problems.
pub fn backends() -> [(&'static str, Settings, f64); 2] {
    [("clarabel", clarabel(), 1e-6), ("native", native(), 1e-9)]
}

/// The L-inf distance of x to an expected vector.
pub fn dist(x: &Col<f64>, e: &[f64]) -> f64 {
    assert_eq!(x.nrows(), e.len(), "length of x");
    (0..e.len())
        .map(|i| (x[i] - e[i]).abs())
        .fold(0.0, f64::max)
}

/// A x.
pub fn mul(a: &Mat<f64>, x: &Col<f64>) -> Col<f64> {
    Col::from_fn(a.nrows(), |i| {
        (0..a.ncols()).map(|j| a[(i, j)] * x[j]).sum()
    })
}

/// Solves p with the native backend, which must be optimal and satisfy the KKT conditions to `tol`, and with
/// Clarabel; when Clarabel is optimal too the objectives must agree to 1e-6 relative. Returns (native,
/// Clarabel).
pub fn native_against_clarabel(p: &Problem, tol: f64) -> Result<(Solution, Solution), String> {
    let s = p.solve_with(&native()).map_err(|e| e.to_string())?;
    if s.status != Status::Optimal {
        return Err(format!("native: status {:?}", s.status));
    }
    kkt(p, &s, tol).map_err(|m| format!("native: {m}"))?;
    let c = p.solve_with(&clarabel()).map_err(|e| e.to_string())?;
    if c.status == Status::Optimal {
        let rel =
            (s.objective - c.objective).abs() / (1.0 + s.objective.abs().max(c.objective.abs()));
        if rel >= 1e-6 {
            return Err(format!(
                "objective {} vs clarabel {}",
                s.objective, c.objective
            ));
        }
    }
    Ok((s, c))
}

/// Random constraints that z0 satisfies: ma inequality rows A z >= b (entries in [-1, 1]), every third
/// active at z0 and row i slack by margin (i + 1) / ma otherwise, and me equality rows E z = f through z0.
/// Returns (A, b, E, f).
pub fn rows_through(
    r: &mut Rng,
    z0: &Col<f64>,
    ma: usize,
    me: usize,
    margin: f64,
) -> (Mat<f64>, Col<f64>, Mat<f64>, Col<f64>) {
    let n = z0.nrows();
    let a = r.mat(ma, n, -1.0, 1.0);
    let az = mul(&a, z0);
    let b = Col::from_fn(ma, |i| {
        if i % 3 == 0 {
            az[i]
        } else {
            az[i] - margin * (i as f64 + 1.0) / ma as f64
        }
    });
    let e = r.mat(me, n, -1.0, 1.0);
    let f = mul(&e, z0);
    (a, b, e, f)
}

/// The Frobenius norm.
pub fn fro(m: &Mat<f64>) -> f64 {
    let mut s = 0.0;
    for j in 0..m.ncols() {
        for i in 0..m.nrows() {
            s += m[(i, j)] * m[(i, j)];
        }
    }
    s.sqrt()
}

/// The 2-norm.
pub fn cnorm(c: &Col<f64>) -> f64 {
    (0..c.nrows()).map(|i| c[i] * c[i]).sum::<f64>().sqrt()
}

/// The KKT residuals of an optimal solution with its multipliers, each relative to the data's scale:
/// [stationarity of C^T (C z - d) = A^T lambda + E^T mu + nu, primal violation, multiplier sign,
/// complementarity].
pub fn kkt_residuals(p: &Problem, sol: &Solution) -> [f64; 4] {
    let n = p.num_columns();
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

/// Checks the KKT conditions of an optimal solution with its multipliers: every residual of
/// [`kkt_residuals`] (relative to the data's scale) at most `tol`.
pub fn kkt(p: &Problem, sol: &Solution, tol: f64) -> Result<(), String> {
    check_kkt_parts(p, sol, tol, true)
}

/// The KKT residuals that need the multipliers (stationarity, sign, complementarity) at most `tol`, and
/// the primal violation too when `primal`.
pub fn check_kkt_parts(p: &Problem, sol: &Solution, tol: f64, primal: bool) -> Result<(), String> {
    let r = kkt_residuals(p, sol);
    for (what, v) in [
        "stationarity",
        "violation",
        "multiplier sign",
        "complementarity",
    ]
    .iter()
    .zip(r)
    {
        if v > tol && (primal || *what != "violation") {
            return Err(format!("KKT {what} {v:e} > {tol:e}"));
        }
    }
    Ok(())
}

/// Panics naming the problem when a KKT residual exceeds 1e-8.
pub fn assert_kkt(name: &str, p: &Problem, sol: &Solution) {
    if let Err(m) = kkt(p, sol, 1e-8) {
        panic!("{name}: {m}");
    }
}

/// Checks that `sol.conflicting` is a Farkas certificate: some y >= 0 on the listed inequalities and bounds
/// (free on equalities) with y^T [A; E; I; -I] = 0 and y^T rhs > 0. The multipliers are found with the
/// crate itself: min ||M y||^2 subject to rhs^T y = 1 and the signs, over the normalised listed rows.
pub fn check_certificate(p: &Problem, sol: &Solution) -> Result<(), String> {
    if sol.conflicting.is_empty() {
        return Err("no certificate".into());
    }
    let n = p.num_columns();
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
    let ys = q.solve().map_err(|e| e.to_string())?;
    if ys.status != Status::Optimal {
        return Err("certificate has y^T b <= 0 on every admissible y".into());
    }
    let my = &m * &ys.x;
    let ynorm = cnorm(&ys.x);
    if cnorm(&my) > 1e-8 * ynorm.max(1.0) {
        return Err(format!(
            "certificate y^T A = {:e} (||y|| {ynorm:e})",
            cnorm(&my)
        ));
    }
    Ok(())
}

/// Panics naming the problem unless `sol.conflicting` is a Farkas certificate.
pub fn assert_certificate(name: &str, p: &Problem, sol: &Solution) {
    if let Err(m) = check_certificate(p, sol) {
        panic!("{name}: {m}");
    }
}

/// Grades a solution of a problem file: [`problem_sets::grade`] (status, objective, feasibility, x), then
/// the dual KKT conditions with the solution's multipliers to `kkt_tol` when optimal (feasibility was
/// graded to `tol.violation`), or the certificate when contradictory.
pub fn grade_solution(
    file: &ProblemFile,
    sol: &Solution,
    tol: Tolerances,
    kkt_tol: f64,
) -> Result<(), String> {
    let x: Vec<f64> = (0..sol.x.nrows()).map(|i| sol.x[i]).collect();
    problem_sets::grade(file, &x, sol.status, tol)?;
    if sol.status == Status::Optimal {
        check_kkt_parts(&file.problem, sol, kkt_tol, false)
    } else {
        check_certificate(&file.problem, sol)
    }
}
