//! The iterations in transformed coordinates y = R_e (x - x_unc) (end of step 3): the images M = A R_e^{-1}
//! and the way back to x.

use super::pricing::residuals;
use super::{ActiveSetSolver, Coords};
use crate::dense::triangular::{solve_upper, solve_upper_right};

impl ActiveSetSolver {
    /// The images M = A R_e^{-1} (once per solve) and b' = b - A x_unc (once per x_unc), then the iterations
    /// go on in y = R_e (x - x_unc), which solve_eqp has just left in yv. There a scan is M y - b' (the same
    /// cost as A x - b), an image m_i = R_e^{-T} a_i is row i of M, and a step is y += t zy: the two
    /// triangular solves of an iteration in x (m_i and the step direction R_e^{-1} zy) are gone.
    /// (Not inlined: it runs once per solve at most, and inlined in `iterate` its code slows the small
    /// problems' loop.)
    #[inline(never)]
    pub(super) fn enter_y_space(&mut self) {
        let (n, ma) = (self.n, self.ma);
        if !self.m_ready {
            self.ym[..ma * n].copy_from_slice(&self.acol[..ma * n]);
            solve_upper_right(
                &self.re,
                n,
                n,
                &self.re_inv[..n],
                &mut self.ym[..ma * n],
                ma,
            );
            self.m_ready = true;
        }
        residuals(
            &self.acol,
            &self.bvec[..ma],
            &self.xunc[..n],
            &mut self.bp[..ma],
        );
        for v in &mut self.bp[..ma] {
            *v = -*v;
        }
        self.coords = Coords::Y;
    }

    /// x = x_unc + R_e^{-1} y after steps in y.
    pub(super) fn sync_x(&mut self) {
        if self.coords != Coords::YAhead {
            return;
        }
        let n = self.n;
        self.zv[..n].copy_from_slice(&self.yv[..n]);
        solve_upper(&self.re, n, n, &self.re_inv[..n], &mut self.zv);
        for ((x, xu), w) in self.x[..n]
            .iter_mut()
            .zip(&self.xunc[..n])
            .zip(&self.zv[..n])
        {
            *x = xu + w;
        }
        self.coords = Coords::Y;
    }
}
