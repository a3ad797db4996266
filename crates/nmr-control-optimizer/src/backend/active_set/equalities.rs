//! Contradictory equalities: the least-squares compromise f' = E z* that replaces f (as LSEI's MODE 1).

use super::ActiveSetSolver;
use super::tuning::{COMPROMISE_PASSES, COMPROMISE_STEP_TOL, TIKHONOV};
use super::workspace::grow;
use crate::dense::qr::householder_qr;
use crate::dense::simd::{dot, norm2};

impl ActiveSetSolver {
    /// Replaces fvec by E z*, z* a least-squares solution of E z = f (proximal passes on
    /// ||E z - f||^2 + eps ||z - z_k||^2).
    pub(super) fn equality_compromise(&mut self) {
        let (n, me) = (self.n, self.me);
        let m = me + n;
        grow(&mut self.lsq, m * (n + 1));
        let mut emax: f64 = 0.0;
        for i in 0..me {
            emax = emax.max(self.enorm[i]);
        }
        let se = (TIKHONOV.sqrt()) * emax.max(f64::MIN_POSITIVE);
        self.zk[..n].fill(0.0);
        for _ in 0..COMPROMISE_PASSES {
            // [E | f - E zk; se I | 0]
            self.lsq.fill(0.0);
            for i in 0..me {
                let row = &self.erow[i * n..i * n + n];
                for j in 0..n {
                    self.lsq[j * m + i] = row[j];
                }
                self.lsq[n * m + i] = self.fvec[i] - dot(row, &self.zk[..n]);
            }
            for j in 0..n {
                self.lsq[j * m + me + j] = se;
            }
            householder_qr(&mut self.lsq, m, n + 1, n);
            for j in 0..n {
                self.tmp[j] = self.lsq[n * m + j];
            }
            // Solve the n x n triangle (leading dimension m).
            for j in (0..n).rev() {
                let piv = self.lsq[j * m + j];
                let xj = if piv != 0.0 { self.tmp[j] / piv } else { 0.0 };
                self.tmp[j] = xj;
                for i in 0..j {
                    self.tmp[i] -= xj * self.lsq[j * m + i];
                }
            }
            let step = norm2(&self.tmp[..n]);
            for j in 0..n {
                self.zk[j] += self.tmp[j];
            }
            if step <= COMPROMISE_STEP_TOL * norm2(&self.zk[..n]) {
                break;
            }
        }
        for i in 0..me {
            self.fvec[i] = dot(&self.erow[i * n..i * n + n], &self.zk[..n]);
        }
    }
}
