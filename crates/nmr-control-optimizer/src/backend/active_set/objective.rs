//! The objective's factor (step 1): R and g with ||C z - d||^2 = ||R z - g||^2 + rss, by Householder
//! reflections, row-by-row rotations or the Gram matrix's Cholesky factor; and the objective at x.

use super::ActiveSetSolver;
use super::tuning::{GRAM_MAX_COND, SHORT_COLUMNS};
use crate::dense::qr::{givens_qr, gram_cholesky, householder_qr, qr_costs, row_supports};
use crate::dense::simd::{dot, gemv_acc};

/// The objective's factor: R and g with ||C z - d||^2 = ||R z - g||^2 + rss, and the scratch of the three
/// ways of computing it.
#[derive(Debug, Default)]
pub(super) struct ObjectiveFactor {
    /// [C | d] then its QR (still [C | d] after the Gram path), mc x (n+1) column-major.
    pub(super) qr: Vec<f64>,
    /// R of C (n x n, column-major), and its largest column norm.
    pub(super) r: Vec<f64>,
    pub(super) r_max: f64,
    /// Whether every column norm of R (= C's column norms, which bound its entries) is at most half of
    /// `SAFE_MAX` (the half covers the rounding of the norms), and none is NaN (`verify`).
    pub(super) r_in_range: bool,
    /// g = (Q^T d)_{1..n}.
    pub(super) g: Vec<f64>,
    /// The squared residual of the objective that no z reduces (||d||^2 - ||g||^2).
    pub(super) rss: f64,
    /// The rows of R and g that can be non-zero are the first r_rows (the rest are zero).
    pub(super) r_rows: usize,
    /// Whether R and g came from the Cholesky factor of [C | d]'s Gram matrix (`gram_cholesky`; qr then still
    /// holds [C | d]) rather than from a QR, and the objective's residual C x - d (mc) on that path.
    pub(super) gram: bool,
    pub(super) cres: Vec<f64>,
    /// Row supports of C, and the scratch of the row-by-row QR (R row-major, one row, R's row spans, rows
    /// already placed).
    pub(super) row_first: Vec<usize>,
    pub(super) row_last: Vec<usize>,
    pub(super) rr: Vec<f64>,
    pub(super) qr_row: Vec<f64>,
    pub(super) rend: Vec<usize>,
    pub(super) placed: Vec<bool>,
}

impl ActiveSetSolver {
    /// R, g and the irreducible residual rss of [C | d] (in qr): from the Cholesky factor of its Gram matrix for
    /// a small, well-conditioned C (`gram_cholesky`); else by rotations row by row when the zeros of C make that
    /// cheaper, by Householder reflections otherwise.
    pub(super) fn factor_objective(&mut self) {
        let (n, mc) = (self.n, self.mc);
        self.objective.gram = false;
        // (The rotations place each row of C at the row of R of its first non-zero column, so that with
        // fewer rows than columns R's non-zero rows need not be the leading ones.)
        self.objective.r_rows = n;
        if let Some(dd) = gram_cholesky(
            &self.objective.qr,
            mc,
            n,
            GRAM_MAX_COND,
            &mut self.objective.r,
            &mut self.objective.g,
        ) {
            self.objective.gram = true;
            // (Cancels when the fit is close; objective_at_x does not use it on this path.)
            self.objective.rss =
                (dd - dot(&self.objective.g[..n], &self.objective.g[..n])).max(0.0);
            return;
        }
        row_supports(
            &self.objective.qr,
            mc,
            n,
            &mut self.objective.row_first,
            &mut self.objective.row_last,
        );
        let (hh, rot) = qr_costs(
            mc,
            n,
            &self.objective.row_first[..mc],
            &self.objective.row_last[..mc],
        );
        if rot < hh {
            self.objective.rss = givens_qr(
                &self.objective.qr,
                mc,
                n,
                &self.objective.row_first,
                &self.objective.row_last,
                &mut self.objective.rr,
                &mut self.objective.g,
                &mut self.objective.qr_row,
                &mut self.objective.rend,
                &mut self.objective.placed,
            );
            for j in 0..n {
                for i in 0..=j {
                    self.objective.r[j * n + i] = self.objective.rr[i * n + j];
                }
                for i in j + 1..n {
                    self.objective.r[j * n + i] = 0.0;
                }
            }
            return;
        }
        householder_qr(&mut self.objective.qr, mc, n + 1, n);
        self.objective.r_rows = mc.min(n);
        self.objective.r.fill(0.0);
        self.objective.g.fill(0.0);
        let k = mc.min(n);
        for j in 0..n {
            let top = (j + 1).min(k);
            self.objective.r[j * n..j * n + top]
                .copy_from_slice(&self.objective.qr[j * mc..j * mc + top]);
        }
        self.objective.g[..k].copy_from_slice(&self.objective.qr[n * mc..n * mc + k]);
        self.objective.rss = self.objective.qr[n * mc + k..n * mc + mc]
            .iter()
            .map(|v| v * v)
            .sum();
    }

    /// ||C x - d||^2: on the Gram path from C itself, else from the QR of [C | d]: ||R x - g||^2 plus the
    /// residual of Q^T d below row n (a sum of squares, so no cancellation, and n^2/2 operations instead of
    /// mc n).
    pub(super) fn objective_at_x(&mut self) -> f64 {
        let n = self.n;
        if self.objective.gram {
            // ||C x - d||^2 from C itself (kept in qr): ||R x - g||^2 + rss would cancel in rss.
            let mc = self.mc;
            let res = &mut self.objective.cres[..mc];
            res.copy_from_slice(&self.objective.qr[n * mc..n * mc + mc]);
            for v in res.iter_mut() {
                *v = -*v;
            }
            gemv_acc(&self.objective.qr, mc, n, 1.0, &self.x[..n], res);
            return dot(res, res);
        }
        let k = self.objective.r_rows;
        let res = &mut self.zv[..k];
        for (r, g) in res.iter_mut().zip(&self.objective.g[..k]) {
            *r = -g;
        }
        if n < SHORT_COLUMNS {
            // Short columns: plain loops beat the blocked sweeps' set-up.
            for j in 0..n {
                let xj = self.x[j];
                let col = &self.objective.r[j * n..j * n + (j + 1).min(k)];
                for (r, c) in res.iter_mut().zip(col) {
                    *r += c * xj;
                }
            }
            return dot(res, res) + self.objective.rss;
        }
        // R x by blocks of four columns, each over the rows down to the block's last diagonal entry.
        let mut j0 = 0;
        while j0 < n {
            let j1 = (j0 + 4).min(n);
            let rows = j1.min(k);
            gemv_acc(
                &self.objective.r[j0 * n..],
                n,
                j1 - j0,
                1.0,
                &self.x[j0..j1],
                &mut res[..rows],
            );
            j0 = j1;
        }
        dot(res, res) + self.objective.rss
    }
}
