//! Shared test support: a deterministic PRNG, the two backends' settings and a KKT checker.
#![allow(dead_code)]

use faer::{Col, Mat};
use nmr_control_optimizer::{BackendKind, Problem, Settings, Solution, Status};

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

/// Checks the KKT conditions of an optimal solution with its multipliers, to `tol` (relative to the data's
/// scale): primal feasibility, dual feasibility (lambda >= 0, nu signs), complementarity and stationarity
/// C^T (C z - d) = A^T lambda + E^T mu + nu.
pub fn kkt(p: &Problem, s: &Solution, tol: f64) -> Result<(), String> {
    let n = p.num_vars();
    let z = &s.x;
    let viol = p.as_ref().max_violation(z.as_ref());
    if viol > tol {
        return Err(format!("primal violation {viol:e}"));
    }
    let r = mul(&p.c, z) - &p.d;
    let ax = mul(&p.a, z);
    let mut scale: f64 = 1.0;
    for i in 0..p.a.nrows() {
        let l = s.inequality_multipliers[i];
        if l < -tol {
            return Err(format!("lambda[{i}] = {l:e} < 0"));
        }
        let nrm = (0..n)
            .map(|j| p.a[(i, j)].powi(2))
            .sum::<f64>()
            .sqrt()
            .max(1e-300);
        let slack = (ax[i] - p.b[i]) / nrm;
        if l * nrm * slack.abs() > tol * (1.0 + l * nrm) * (1.0 + p.b[i].abs() / nrm) {
            return Err(format!(
                "complementarity row {i}: lambda {l:e}, slack {slack:e}"
            ));
        }
        scale = scale.max(l.abs() * nrm);
    }
    for j in 0..n {
        let nu = s.bound_multipliers[j];
        let at_lo = (z[j] - p.lower[j]).abs() <= tol * (1.0 + p.lower[j].abs());
        let at_hi = (p.upper[j] - z[j]).abs() <= tol * (1.0 + p.upper[j].abs());
        if nu > tol * (1.0 + nu.abs()) && !at_lo {
            return Err(format!(
                "nu[{j}] = {nu:e} > 0 but z[{j}] = {} not at lower",
                z[j]
            ));
        }
        if nu < -tol * (1.0 + nu.abs()) && !at_hi {
            return Err(format!(
                "nu[{j}] = {nu:e} < 0 but z[{j}] = {} not at upper",
                z[j]
            ));
        }
        scale = scale.max(nu.abs());
    }
    for i in 0..p.e.nrows() {
        let nrm = (0..n).map(|j| p.e[(i, j)].powi(2)).sum::<f64>().sqrt();
        scale = scale.max(s.equality_multipliers[i].abs() * nrm);
    }
    let mut worst: f64 = 0.0;
    for j in 0..n {
        let g: f64 = (0..p.c.nrows()).map(|i| p.c[(i, j)] * r[i]).sum();
        let h: f64 = (0..p.a.nrows())
            .map(|i| p.a[(i, j)] * s.inequality_multipliers[i])
            .sum::<f64>()
            + (0..p.e.nrows())
                .map(|i| p.e[(i, j)] * s.equality_multipliers[i])
                .sum::<f64>()
            + s.bound_multipliers[j];
        let cn: f64 = (0..p.c.nrows())
            .map(|i| p.c[(i, j)].powi(2))
            .sum::<f64>()
            .sqrt();
        let rn: f64 = (0..r.nrows()).map(|i| r[i].powi(2)).sum::<f64>().sqrt();
        scale = scale.max(cn * rn);
        worst = worst.max((g - h).abs());
    }
    if worst > tol * scale {
        return Err(format!("stationarity residual {worst:e} (scale {scale:e})"));
    }
    Ok(())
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
