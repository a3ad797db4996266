//! Solver settings with documented defaults.

use crate::Error;

/// Which solver runs the problem.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum BackendKind {
    /// The exact dense active-set solver on the least-squares form (the default; allocation-free after the
    /// first solve at a given size).
    #[default]
    ActiveSet,
    /// Clarabel's interior-point solver: the cross-check and the fallback for large problems.
    Clarabel,
    /// The active-set solver up to [`Settings::auto_clarabel_above`] variables, Clarabel above.
    Auto,
}

/// Tolerances, limits and switches. All tolerances are relative to the data's scale.
#[derive(Debug, Clone, PartialEq)]
pub struct Settings {
    /// The backend. Default [`BackendKind::ActiveSet`].
    pub backend: BackendKind,
    /// Start from the previous solve's active set. Default `true`.
    pub warm_start: bool,
    /// Bound on active-set changes (adds + drops) per solve; bounds the time of a solve. Default 1000.
    pub max_iterations: usize,
    /// A row counts as violated when (b_i - a_i z) / ||a_i|| exceeds this. This is what separates a degenerate
    /// vertex from an infeasible one. Default 1e-10.
    pub feasibility_tolerance: f64,
    /// A diagonal entry of a triangular factor counts as zero below this times the largest one. Default 1e-9.
    pub rank_tolerance: f64,
    /// Clarabel's tol_gap_abs, tol_gap_rel and tol_feas. Default 1e-10.
    pub clarabel_tolerance: f64,
    /// With [`BackendKind::Auto`], Clarabel is used above this many variables. Default 200.
    pub auto_clarabel_above: usize,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            backend: BackendKind::ActiveSet,
            warm_start: true,
            max_iterations: 1000,
            feasibility_tolerance: 1e-10,
            rank_tolerance: 1e-9,
            clarabel_tolerance: 1e-10,
            auto_clarabel_above: 200,
        }
    }
}

impl Settings {
    /// Checks every field's range.
    pub fn validate(&self) -> Result<(), Error> {
        let positive = |name, v: f64| {
            if v.is_finite() && v > 0.0 && v < 1.0 {
                Ok(())
            } else {
                Err(Error::InvalidSetting {
                    name,
                    why: "must be finite, positive and below 1",
                })
            }
        };
        positive("feasibility_tolerance", self.feasibility_tolerance)?;
        positive("rank_tolerance", self.rank_tolerance)?;
        positive("clarabel_tolerance", self.clarabel_tolerance)?;
        if self.max_iterations == 0 {
            return Err(Error::InvalidSetting {
                name: "max_iterations",
                why: "must be at least 1",
            });
        }
        Ok(())
    }
}
