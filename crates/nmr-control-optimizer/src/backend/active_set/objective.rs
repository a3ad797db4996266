//! The objective's factor (step 1): R and g with ||C z - d||^2 = ||R z - g||^2 + rss, by Householder
//! reflections, row-by-row rotations or the Gram matrix's Cholesky factor; and the objective at x.

use super::ActiveSetSolver;
use super::tuning::{GRAM_MAX_COND, SHORT_COLUMNS};
use crate::dense::qr::{givens_qr, gram_cholesky, householder_qr, qr_costs, row_supports};
use crate::dense::simd::{dot, gemv_acc};

impl ActiveSetSolver {
    /// R, g and the irreducible residual rss of [C | d] (in qr): from the Cholesky factor of its Gram matrix for
    /// a small, well-conditioned C (`gram_cholesky`); else by rotations row by row when the zeros of C make that
    /// cheaper, by Householder reflections otherwise.
    pub(super) fn factor_objective(&mut self) {
        let (n, mc) = (self.n, self.mc);
        self.gram = false;
        // (The rotations place each row of C at the row of R of its first non-zero column, so that with
        // fewer rows than columns R's non-zero rows need not be the leading ones.)
        self.r_rows = n;
        if let Some(dd) = gram_cholesky(&self.qr, mc, n, GRAM_MAX_COND, &mut self.r, &mut self.g) {
            self.gram = true;
            // (Cancels when the fit is close; objective_at_x does not use it on this path.)
            self.rss = (dd - dot(&self.g[..n], &self.g[..n])).max(0.0);
            return;
        }
        row_supports(&self.qr, mc, n, &mut self.row_first, &mut self.row_last);
        let (hh, rot) = qr_costs(mc, n, &self.row_first[..mc], &self.row_last[..mc]);
        if rot < hh {
            self.rss = givens_qr(
                &self.qr,
                mc,
                n,
                &self.row_first,
                &self.row_last,
                &mut self.rr,
                &mut self.g,
                &mut self.qr_row,
                &mut self.rend,
                &mut self.placed,
            );
            for j in 0..n {
                for i in 0..=j {
                    self.r[j * n + i] = self.rr[i * n + j];
                }
                for i in j + 1..n {
                    self.r[j * n + i] = 0.0;
                }
            }
            return;
        }
        householder_qr(&mut self.qr, mc, n + 1, n);
        self.r_rows = mc.min(n);
        self.r.fill(0.0);
        self.g.fill(0.0);
        let k = mc.min(n);
        for j in 0..n {
            let top = (j + 1).min(k);
            self.r[j * n..j * n + top].copy_from_slice(&self.qr[j * mc..j * mc + top]);
        }
        self.g[..k].copy_from_slice(&self.qr[n * mc..n * mc + k]);
        self.rss = self.qr[n * mc + k..n * mc + mc].iter().map(|v| v * v).sum();
    }

    /// ||C x - d||^2: on the Gram path from C itself, else from the QR of [C | d]: ||R x - g||^2 plus the
    /// residual of Q^T d below row n (a sum of squares, so no cancellation, and n^2/2 operations instead of
    /// mc n).
    pub(super) fn objective_at_x(&mut self) -> f64 {
        let n = self.n;
        if self.gram {
            // ||C x - d||^2 from C itself (kept in qr): ||R x - g||^2 + rss would cancel in rss.
            let mc = self.mc;
            let res = &mut self.cres[..mc];
            res.copy_from_slice(&self.qr[n * mc..n * mc + mc]);
            for v in res.iter_mut() {
                *v = -*v;
            }
            gemv_acc(&self.qr, mc, n, 1.0, &self.x[..n], res);
            return dot(res, res);
        }
        let k = self.r_rows;
        let res = &mut self.zv[..k];
        for (r, g) in res.iter_mut().zip(&self.g[..k]) {
            *r = -g;
        }
        if n < SHORT_COLUMNS {
            // Short columns: plain loops beat the blocked sweeps' set-up.
            for j in 0..n {
                let xj = self.x[j];
                let col = &self.r[j * n..j * n + (j + 1).min(k)];
                for (r, c) in res.iter_mut().zip(col) {
                    *r += c * xj;
                }
            }
            return dot(res, res) + self.rss;
        }
        // R x by blocks of four columns, each over the rows down to the block's last diagonal entry.
        let mut j0 = 0;
        while j0 < n {
            let j1 = (j0 + 4).min(n);
            let rows = j1.min(k);
            gemv_acc(
                &self.r[j0 * n..],
                n,
                j1 - j0,
                1.0,
                &self.x[j0..j1],
                &mut res[..rows],
            );
            j0 = j1;
        }
        dot(res, res) + self.rss
    }
}
