//! [`Command`]: what one cycle of the [`Controller`](super::Controller) produced, and its [`CycleStatus`].

use std::sync::Arc;
use std::time::Duration;

use nmr_control_optimizer::Status;

use super::Report;
use crate::{Error, Mode};

/// How a cycle ended. Anything but [`CycleStatus::Ok`] comes with the safe command (no motion: x = 0).
#[derive(Debug)]
#[non_exhaustive]
pub enum CycleStatus {
    /// The problem was solved to optimality; x is the command.
    Ok,
    /// No cycle has run yet.
    NotStepped,
    /// The solver ended without an optimum: contradictory constraints (the [`Report`] names the fixtures
    /// whose rows conflict) or the iteration limit.
    SolverFailed(Status),
    /// A fixture could not fill its rows: the state it reads holds a NaN or an infinity (the error names
    /// the object), a name it reads no longer resolves, its block would take the tableau beyond the
    /// [`SizeLimits`](super::SizeLimits) or beyond what was allocated, its rows are not finite, or one of its
    /// callbacks returned an error or panicked.
    FixtureFailed {
        /// The fixture's name.
        fixture: Arc<str>,
        /// What went wrong.
        error: Error,
    },
    /// The optimizer rejected the tableau (a protocol or shape error, a backend failure): a bug or misuse,
    /// never a mathematical outcome.
    OptimizerMisuse(nmr_control_optimizer::Error),
    /// The optimizer panicked (a bug in it, caught): while sizing its tableau ("allocate"), handing out a
    /// block ("block") or solving ("solve"). The next cycle starts the solver cold.
    OptimizerPanicked(&'static str),
    /// `step` was called with a period that is not finite and positive.
    InvalidPeriod,
    /// The solver returned a non-finite x (never expected; guarded all the same).
    NonFiniteSolution,
}

impl CycleStatus {
    /// True only for [`CycleStatus::Ok`].
    pub fn is_ok(&self) -> bool {
        matches!(self, CycleStatus::Ok)
    }

    /// The failing fixture's name, for [`CycleStatus::FixtureFailed`].
    pub fn failed_fixture(&self) -> Option<&str> {
        match self {
            CycleStatus::FixtureFailed { fixture, .. } => Some(fixture),
            _ => None,
        }
    }
}

impl std::fmt::Display for CycleStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CycleStatus::Ok => f.write_str("ok"),
            CycleStatus::NotStepped => f.write_str("no cycle run yet"),
            CycleStatus::SolverFailed(s) => write!(f, "solver failed: {s}"),
            CycleStatus::FixtureFailed { fixture, error } => {
                write!(f, "fixture {fixture:?} failed: {error}")
            }
            CycleStatus::OptimizerMisuse(e) => write!(f, "optimizer misuse: {e}"),
            CycleStatus::OptimizerPanicked(during) => {
                write!(f, "the optimizer panicked in {during}")
            }
            CycleStatus::InvalidPeriod => {
                f.write_str("invalid period (dt must be finite, positive, with a finite inverse)")
            }
            CycleStatus::NonFiniteSolution => f.write_str("non-finite solution"),
        }
    }
}

/// The outcome of one cycle: the motion command, in the controller's [`Mode`], and why it is what it is.
///
/// x has one entry per motion variable and is always finite. Its units are the mode's:
/// in [`Mode::JointIncrement`] x is this cycle's joint increment dq (rad or m), in [`Mode::JointVelocity`]
/// it is the joint velocity q' (rad/s or m/s) to hold for dt. When the cycle fails
/// ([`is_safe_stop`](Self::is_safe_stop)), x = 0: no motion in either mode.
///
/// It also says what the cycle cost: [`fill_time`](Self::fill_time) and [`solve_time`](Self::solve_time),
/// the wall time of its two parts (measured with [`std::time::Instant`], no allocation), and the solver's
/// [`iterations`](Self::iterations).
#[derive(Debug)]
pub struct Command {
    pub(super) x: Vec<f64>,
    pub(super) slacks: Vec<f64>,
    pub(super) mode: Mode,
    pub(super) dt: f64,
    pub(super) outcome: CycleStatus,
    pub(super) report: Report,
    pub(super) objective: f64,
    pub(super) iterations: usize,
    pub(super) fill_time: Duration,
    pub(super) solve_time: Duration,
}

impl Command {
    pub(super) fn new(num_vars: usize, mode: Mode) -> Self {
        Command {
            x: vec![0.0; num_vars],
            slacks: Vec::new(),
            mode,
            dt: 0.0,
            outcome: CycleStatus::NotStepped,
            report: Report::default(),
            objective: 0.0,
            iterations: 0,
            fill_time: Duration::ZERO,
            solve_time: Duration::ZERO,
        }
    }

    /// Sets the safe command (x = 0, no slacks used) with the given outcome. The report is kept.
    pub(super) fn stop(&mut self, outcome: CycleStatus) {
        self.x.fill(0.0);
        self.slacks.fill(0.0);
        self.outcome = outcome;
    }

    /// The motion variables x, in the units of [`mode`](Self::mode). Zero on a safe stop.
    pub fn x(&self) -> &[f64] {
        &self.x
    }

    /// The slacks of the cycle's fixtures, in their slack ranges' order (zero on a safe stop).
    pub fn slacks(&self) -> &[f64] {
        &self.slacks
    }

    /// What x means.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// The cycle's period in seconds.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// How the cycle ended.
    pub fn outcome(&self) -> &CycleStatus {
        &self.outcome
    }

    /// The solver's status, when the cycle got as far as a solve.
    pub fn status(&self) -> Option<Status> {
        match self.outcome {
            CycleStatus::Ok | CycleStatus::NonFiniteSolution => Some(Status::Optimal),
            CycleStatus::SolverFailed(s) => Some(s),
            _ => None,
        }
    }

    /// The fixtures whose rows conflict, on a contradiction, and the fixtures whose recovery is blocked
    /// after an optimal solve (see [`Report`]; empty when neither happened).
    pub fn report(&self) -> &Report {
        &self.report
    }

    /// True when the cycle failed and x is the safe command (no motion).
    pub fn is_safe_stop(&self) -> bool {
        !self.outcome.is_ok()
    }

    /// ||C z - d||^2 + slack costs at the solution (0 on a safe stop).
    pub fn objective(&self) -> f64 {
        self.objective
    }

    /// The solver's active-set changes in this cycle.
    pub fn iterations(&self) -> usize {
        self.iterations
    }

    /// Wall time of the cycle's fill part: updating the offset kinematics, checking the state the fixtures
    /// read, the counting pass and allocation, then every active fixture's `update_data` and the checks of
    /// the rows it wrote. When a fixture fails, the time up to its failure; zero when the cycle stopped
    /// before filling (an invalid period) and before the first cycle.
    pub fn fill_time(&self) -> Duration {
        self.fill_time
    }

    /// Wall time of the cycle's solve part: the optimizer's solve of the filled tableau (an optimum, a
    /// contradiction or the iteration limit alike), plus, in a cycle where two or more recoveries are blocked,
    /// the second solve that names them (see [`Report`]). Zero when the cycle stopped before the solve (an invalid
    /// period, a fixture that failed while filling) and before the first cycle. Turning the solution into
    /// the command (copying x, mapping a certificate to the fixtures) is in neither part, so
    /// `fill_time + solve_time` is a little under the wall time of [`Controller::step`](super::Controller::step).
    pub fn solve_time(&self) -> Duration {
        self.solve_time
    }

    fn valid_dt(&self) -> bool {
        valid_period(self.dt)
    }

    /// This cycle's joint increments dq = x (increment mode) or dt x (velocity mode).
    pub fn joint_increments(&self) -> impl ExactSizeIterator<Item = f64> + '_ {
        let s = match self.mode {
            Mode::JointIncrement => 1.0,
            Mode::JointVelocity if self.valid_dt() => self.dt,
            Mode::JointVelocity => 0.0,
        };
        self.x.iter().map(move |v| s * v)
    }

    /// The joint velocities q' = x / dt (increment mode) or x (velocity mode). Zero on a safe stop.
    pub fn joint_velocities(&self) -> impl ExactSizeIterator<Item = f64> + '_ {
        let s = match self.mode {
            Mode::JointIncrement if self.valid_dt() => 1.0 / self.dt,
            Mode::JointIncrement => 0.0,
            Mode::JointVelocity => 1.0,
        };
        self.x.iter().map(move |v| s * v)
    }
}

/// A period the controller accepts: finite, positive, with a finite inverse.
pub(super) fn valid_period(dt: f64) -> bool {
    dt.is_finite() && dt > 0.0 && (1.0 / dt).is_finite()
}
