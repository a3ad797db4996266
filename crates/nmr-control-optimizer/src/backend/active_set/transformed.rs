//! The iterations in transformed coordinates y = R_e (x - x_unc) (end of step 3): the images M = A R_e^{-1}
//! and the way back to x.

use super::pricing::residuals;
use super::{ActiveSetSolver, Coords};
use crate::dense::triangular::{solve_upper, solve_upper_right};

/// The iterations in transformed coordinates (`enter_y_space`): the images M = A R_e^{-1} of A's rows
/// (ma x n, column-major; `images_ready` once computed in a solve), b' = b - A x_unc, and the point
/// y = R_e (x - x_unc), so that A x - b = M y - b' and a step moves y along the remainder zy itself.
#[derive(Debug, Default)]
pub(super) struct Transformed {
    pub(super) ym: Vec<f64>,
    pub(super) bp: Vec<f64>,
    pub(super) yv: Vec<f64>,
    pub(super) images_ready: bool,
    /// Which of x and y the iterations run on.
    pub(super) coords: Coords,
    /// The problem qualifies (at least Y_MIN_N variables, no finite bounds, whose scan needs x).
    pub(super) eligible: bool,
}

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
        if !self.transformed.images_ready {
            self.transformed.ym[..ma * n].copy_from_slice(&self.acol[..ma * n]);
            solve_upper_right(
                &self.re,
                n,
                n,
                &self.re_inv[..n],
                &mut self.transformed.ym[..ma * n],
                ma,
            );
            self.transformed.images_ready = true;
        }
        residuals(
            &self.acol,
            &self.bvec[..ma],
            &self.xunc[..n],
            &mut self.transformed.bp[..ma],
        );
        for v in &mut self.transformed.bp[..ma] {
            *v = -*v;
        }
        self.transformed.coords = Coords::Y;
    }

    /// x = x_unc + R_e^{-1} y after steps in y.
    pub(super) fn sync_x(&mut self) {
        if self.transformed.coords != Coords::YAhead {
            return;
        }
        let n = self.n;
        self.zv[..n].copy_from_slice(&self.transformed.yv[..n]);
        solve_upper(&self.re, n, n, &self.re_inv[..n], &mut self.zv);
        for ((x, xu), w) in self.x[..n]
            .iter_mut()
            .zip(&self.xunc[..n])
            .zip(&self.zv[..n])
        {
            *x = xu + w;
        }
        self.transformed.coords = Coords::Y;
    }
}
