//! [`Controller`]: the fail-safe per-cycle loop over the fixtures (upstream's mtsVFController, made safe).

mod checks;
mod command;
mod cycle;
mod force;
mod limits;
mod report;
mod scale;

use std::any::Any;
use std::sync::Arc;
use std::time::{Duration, Instant};

use nmr_control_optimizer::{BlockSize, ControlOptimizer, Problem, Settings};

pub use command::{Command, CycleStatus};
pub use force::{Contact, WRENCH_RANK_CUTOFF, Wrench};
pub use limits::SizeLimits;
pub use report::{
    BLOCKED_RECOVERY_TOLERANCE, BlockedRecovery, Conflict, LocalConstraint, Placement, Report,
};
pub use scale::{BadlyScaled, SCALE_SPREAD};

use crate::{Error, Fixture, Mode, State};
use cycle::guarded;
use limits::SizeSum;

/// A fixture the controller can also hand back by its concrete type.
trait AnyFixture: Fixture {
    fn as_any(&self) -> &dyn Any;
    fn as_any_mut(&mut self) -> &mut dyn Any;
}

impl<T: Fixture + 'static> AnyFixture for T {
    fn as_any(&self) -> &dyn Any {
        self
    }
    fn as_any_mut(&mut self) -> &mut dyn Any {
        self
    }
}

/// Where a fixture sat in one cycle.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
struct Slot {
    in_cycle: bool,
    size: BlockSize,
    objective: usize,
    inequality: usize,
    equality: usize,
    slack: usize,
}

impl Slot {
    fn placement(&self) -> Placement {
        let s = self.size;
        Placement {
            objective: self.objective..self.objective + s.objective_rows,
            inequality: self.inequality..self.inequality + s.inequality_rows,
            equality: self.equality..self.equality + s.equality_rows,
            slacks: self.slack..self.slack + s.slacks,
        }
    }
}

struct Entry {
    name: Arc<str>,
    fixture: Box<dyn AnyFixture>,
    active: bool,
    initialized: bool,
    /// The size reserved in the last counting pass (`None`: not in it).
    last_size: Option<BlockSize>,
    slot: Slot,
}

/// The per-cycle controller: it owns the [`State`], the fixtures (by name, in insertion order) and the
/// optimizer, and turns them into a [`Command`] every cycle.
///
/// [`step`](Self::step) runs the tableau protocol over the active fixtures in insertion order: update the
/// offset kinematics, check the state each fixture [`reads`](Fixture::reads) for non-finite values, sum
/// the fixtures' [`size`](Fixture::size)s within the [`SizeLimits`], allocate (storage reused when the
/// sizes were seen before), hand each fixture its [`Block`](crate::Block) to
/// [`update_data`](Fixture::update_data) and check the rows it wrote, then solve. z = [x; s]: the x
/// columns are the motion variables in the units of the controller's [`Mode`]; the slack columns follow,
/// each active fixture owning a contiguous range in insertion order.
///
/// Fail-safe: every callback of a fixture (`initialize`, `reads`, `size`, `update_data`, its drop) runs
/// inside the controller's panic guard. When anything goes wrong in a cycle (a fixture's state or rows
/// hold NaN, a fixture returns an error or panics, its block would take the tableau beyond the
/// [`SizeLimits`], the solver finds a contradiction, the optimizer rejects the tableau or panics), the
/// command is x = 0 (no motion), its [`CycleStatus`] says why and names the fixture at fault, and on a
/// contradiction its [`Report`] names the fixtures whose rows conflict (mapped back from the solver's
/// certificate). The command is never NaN.
///
/// Blocked recoveries: a region or limit fixture found inside its margin band pushes out through its
/// recovery slack ([`Fixture::recovery_slack`]); when the other hard rows grant none of the push-out, the
/// cycle is OK (the robot is held, never deeper) and the [`Report`] lists the fixture among its
/// [`blocked_recoveries`](Report::blocked_recoveries). When two or more are blocked, the tableau is solved
/// once more with their push-outs made hard, and the certificate of that contradiction names the fixtures
/// that hold each other (the report's [`conflicts`](Report::conflicts)); the optimizer's
/// [`solution`](ControlOptimizer::solution) is then that solve's, the command the cycle's. Sizes are summed in checked arithmetic and compared with the
/// limits before anything is allocated. In [`add`](Self::add), [`replace`](Self::replace) and
/// [`insert`](Self::insert) a failing or panicking `initialize` is an [`Error::Fixture`] naming the fixture.
///
/// Sizes: [`num_vars`](Self::num_vars) is the number of motion variables x only, as in
/// [`ControlOptimizer::num_vars`]; the slacks are counted apart ([`Placement::slacks`], the command's
/// [`slacks`](Command::slacks)). A fixture's objective rows ([`BlockSize::objective_rows`],
/// [`Placement::objective`]) are the rows it writes, never the slack-cost rows the tableau adds.
///
/// The last command: after every cycle the controller writes the command's joint velocities (zero after a
/// failed cycle) into [`State::commanded_velocities`], apart from the measured
/// [`JointState::velocities`](crate::JointState::velocities), for fixtures that limit how the command
/// changes (acceleration limits).
///
/// Forces: after a cycle, [`contact`](Self::contact) gives any region or limit fixture's clearance and
/// the force its rows exerted (the multipliers of its rows, as a joint-space force and a wrench on its
/// point; see [`Contact`]), without allocating: for reports, tests and haptic feedback.
///
/// Changes (add, replace, activate, deactivate, remove) take effect on the next [`step`](Self::step).
/// A steady cycle does not allocate, and neither does a cycle whose sizes were seen before.
///
/// Every command carries the wall time of the cycle's two parts, measured with [`std::time::Instant`]:
/// [`fill_time`](Command::fill_time) (state checks, counting pass, every fixture's `update_data` and the
/// checks of its rows) and [`solve_time`](Command::solve_time) (the optimizer's solve), each zero when the
/// cycle stopped before that part.
///
/// ```
/// use nalgebra::{DMatrix, DVector};
/// use saw_controllers::{ConstantFixture, Controller, Mode, State, VfData, VfDataPiece};
///
/// // Two variables: track x = (1, 2) but keep x0 + x1 <= 1.
/// let track = VfDataPiece::new()
///     .with_objective(DMatrix::identity(2, 2), DVector::from_vec(vec![1.0, 2.0]))?;
/// let limit = VfDataPiece::new()
///     .with_inequality(DMatrix::from_row_slice(1, 2, &[-1.0, -1.0]), DVector::from_vec(vec![-1.0]))?;
/// let mut controller = Controller::new(2, Mode::JointIncrement, State::new());
/// controller.add("track", ConstantFixture::new(VfData::new("track").with_piece(track)))?;
/// controller.add("limit", ConstantFixture::new(VfData::new("limit").with_piece(limit)))?;
/// let command = controller.step(0.001);
/// assert!(command.outcome().is_ok());
/// // x = (0, 1): the point of x0 + x1 <= 1 nearest (1, 2).
/// assert!((command.x()[0] - 0.0).abs() < 1e-9 && (command.x()[1] - 1.0).abs() < 1e-9);
///
/// // A contradiction: x0 >= 2 on top of x0 + x1 <= 1 and x1 >= 0. No motion, and the report names the
/// // fixtures whose rows conflict.
/// let more = VfDataPiece::new().with_inequality(DMatrix::identity(2, 2), DVector::from_vec(vec![2.0, 0.0]))?;
/// controller.add("more", ConstantFixture::new(VfData::new("more").with_piece(more)))?;
/// let command = controller.step(0.001);
/// assert!(command.is_safe_stop() && command.x() == [0.0, 0.0]);
/// assert!(command.report().names("limit") && command.report().names("more"));
/// assert!(!command.report().names("track"));
/// # Ok::<(), saw_controllers::Error>(())
/// ```
pub struct Controller {
    optimizer: ControlOptimizer,
    state: State,
    mode: Mode,
    fixtures: Vec<Entry>,
    command: Command,
    layout: u64,
    /// The set of fixtures or their activity changed since the last counting pass.
    dirty: bool,
    limits: SizeLimits,
    /// The multipliers of the last cycle's solve, for [`contact`](Self::contact).
    multipliers: force::Multipliers,
}

impl std::fmt::Debug for Controller {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Controller")
            .field("num_vars", &self.optimizer.num_vars())
            .field("mode", &self.mode)
            .field(
                "fixtures",
                &self
                    .fixtures
                    .iter()
                    .map(|e| (&*e.name, e.active))
                    .collect::<Vec<_>>(),
            )
            .field("command", &self.command)
            .finish_non_exhaustive()
    }
}

impl Controller {
    /// A controller over `num_vars` motion variables in `mode`, owning `state`, with the optimizer's default
    /// [`Settings`].
    pub fn new(num_vars: usize, mode: Mode, state: State) -> Self {
        Self::from_optimizer(ControlOptimizer::new(num_vars), mode, state)
    }

    /// A controller whose optimizer uses `settings` (rejected when out of range).
    pub fn with_settings(
        num_vars: usize,
        mode: Mode,
        state: State,
        settings: Settings,
    ) -> Result<Self, Error> {
        let optimizer = ControlOptimizer::with_settings(num_vars, settings)?;
        Ok(Self::from_optimizer(optimizer, mode, state))
    }

    fn from_optimizer(optimizer: ControlOptimizer, mode: Mode, mut state: State) -> Self {
        let layout = state.layout();
        let n = optimizer.num_vars();
        if state.commanded_velocities().len() != n {
            state.set_commanded_velocities(&vec![0.0; n]);
        }
        Controller {
            command: Command::new(optimizer.num_vars(), mode),
            optimizer,
            state,
            mode,
            fixtures: Vec::new(),
            layout,
            dirty: true,
            limits: SizeLimits::DEFAULT,
            multipliers: force::Multipliers::default(),
        }
    }

    /// The limits on one cycle's tableau.
    pub fn size_limits(&self) -> SizeLimits {
        self.limits
    }

    /// Sets the limits on one cycle's tableau (from the next cycle on).
    pub fn set_size_limits(&mut self, limits: SizeLimits) {
        self.limits = limits;
    }

    /// Number of motion variables x (the length of the command's x; slacks not included).
    pub fn num_vars(&self) -> usize {
        self.optimizer.num_vars()
    }

    /// What x means.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// The state.
    pub fn state(&self) -> &State {
        &self.state
    }

    /// The state, to update in place before a cycle (joint positions, measured velocities and kinematics,
    /// sensors). Objects may also be added; fixtures re-resolve their names on the next cycle when the
    /// store's layout changes. The controller overwrites
    /// [`commanded_velocities`](State::commanded_velocities) after every cycle (and resets it to zero
    /// before a cycle if its length is not [`num_vars`](Self::num_vars)).
    pub fn state_mut(&mut self) -> &mut State {
        &mut self.state
    }

    /// The optimizer, holding the last cycle's tableau and solution.
    pub fn optimizer(&self) -> &ControlOptimizer {
        &self.optimizer
    }

    /// The optimizer, mutably (its solver's settings and warm start). Do not run the tableau protocol on it
    /// between cycles if you rely on [`placement`](Self::placement) or [`to_problem`](Self::to_problem).
    pub fn optimizer_mut(&mut self) -> &mut ControlOptimizer {
        &mut self.optimizer
    }

    /// The last cycle's tableau as a [`Problem`], to dump a bad cycle
    /// ([`Problem::to_json_file`]) and study it offline. When a fixture fails while filling, the tableau
    /// holds the rows written up to the failure; when a cycle stops before the filling pass (non-finite
    /// state, invalid period), it is the previous cycle's.
    pub fn to_problem(&mut self) -> Result<Problem, Error> {
        Ok(self.optimizer.to_problem()?)
    }

    /// The last cycle's command.
    pub fn command(&self) -> &Command {
        &self.command
    }

    fn find(&self, name: &str) -> Option<usize> {
        self.fixtures.iter().position(|e| &*e.name == name)
    }

    fn find_or_err(&self, name: &str) -> Result<usize, Error> {
        self.find(name)
            .ok_or_else(|| Error::UnknownFixture(name.to_string()))
    }

    /// Adds an active fixture named `name` after the others. Its names are resolved against the state now:
    /// when its `initialize` fails or panics, the [`Error::Fixture`] names it (its source names a missing
    /// kinematics or sensor) and the controller is unchanged. A name already used is an error.
    pub fn add(
        &mut self,
        name: impl Into<String>,
        mut fixture: impl Fixture + 'static,
    ) -> Result<(), Error> {
        let name = name.into();
        if self.find(&name).is_some() {
            return Err(Error::DuplicateName {
                kind: "fixture",
                name,
            });
        }
        let name: Arc<str> = Arc::from(name);
        initialize(&name, &mut fixture, &self.state)?;
        self.fixtures.push(Entry {
            name,
            fixture: Box::new(fixture),
            active: true,
            initialized: true,
            last_size: None,
            slot: Slot::default(),
        });
        self.reserve_capacity();
        self.dirty = true;
        Ok(())
    }

    /// Set-up time (a fixture was added or replaced): reserves the tableau's storage and the report's room
    /// for the largest tableau the fixtures can ask for, every fixture (active or not) at its
    /// [`max_size`](Fixture::max_size), so that no later cycle allocates for sizes it has not seen: a
    /// recovery slack that appears when the tool enters a margin band, a fixture activated again. A
    /// fixture whose bound panics or alone exceeds the [`SizeLimits`] is left out (a cycle that asks for
    /// that much fails, naming it, before anything is allocated).
    fn reserve_capacity(&mut self) {
        let state = &self.state;
        let mut sum = SizeSum::default();
        for e in &self.fixtures {
            let fixture = &e.fixture;
            if let Some(size) = guarded(|| fixture.max_size(state)) {
                // Beyond the limits: the sum is unchanged, the fixture left out.
                let _ = sum.add(size, self.limits);
            }
        }
        let total = sum.total;
        // Within the limits by construction; a refusal only means the cycles allocate as before.
        let _ = guarded(|| self.optimizer.reserve(total));
        let report = &mut self.command.report;
        let worst = total.inequality_rows + total.equality_rows + 2 * total.slacks;
        report
            .conflicts
            .reserve(worst.saturating_sub(report.conflicts.len()));
        // Room for every fixture's blocked recovery, and for naming every fixture badly scaled.
        report
            .blocked
            .reserve(self.fixtures.len().saturating_sub(report.blocked.len()));
        report.badly_scaled.reserve(
            self.fixtures
                .len()
                .saturating_sub(report.badly_scaled.len()),
        );
        self.command
            .slacks
            .reserve(total.slacks.saturating_sub(self.command.slacks.len()));
    }

    /// Replaces the fixture named `name`, keeping its position and its activity. The new fixture is
    /// initialised first; when that fails or panics the old one stays and the [`Error::Fixture`] names it.
    /// If the old fixture panics when dropped, the replacement is done and the error says so.
    pub fn replace(
        &mut self,
        name: &str,
        mut fixture: impl Fixture + 'static,
    ) -> Result<(), Error> {
        let i = self.find_or_err(name)?;
        let e = &mut self.fixtures[i];
        initialize(&e.name, &mut fixture, &self.state)?;
        let old = std::mem::replace(&mut e.fixture, Box::new(fixture));
        e.initialized = true;
        let name = Arc::clone(&e.name);
        self.reserve_capacity();
        self.dirty = true;
        drop_guarded(&name, old)
    }

    /// Adds the fixture, or replaces the one of that name.
    pub fn insert(&mut self, name: &str, fixture: impl Fixture + 'static) -> Result<(), Error> {
        if self.find(name).is_some() {
            self.replace(name, fixture)
        } else {
            self.add(name, fixture)
        }
    }

    /// Removes the fixture named `name`. If it panics when dropped, it is removed all the same and the error
    /// says so.
    pub fn remove(&mut self, name: &str) -> Result<(), Error> {
        let i = self.find_or_err(name)?;
        let e = self.fixtures.remove(i);
        self.dirty = true;
        drop_guarded(&e.name, e.fixture)
    }

    /// Makes the fixture take part from the next cycle on.
    pub fn activate(&mut self, name: &str) -> Result<(), Error> {
        let i = self.find_or_err(name)?;
        self.fixtures[i].active = true;
        self.dirty = true;
        Ok(())
    }

    /// Leaves the fixture out from the next cycle on.
    pub fn deactivate(&mut self, name: &str) -> Result<(), Error> {
        let i = self.find_or_err(name)?;
        self.fixtures[i].active = false;
        self.dirty = true;
        Ok(())
    }

    /// Deactivates every fixture (upstream's DeactivateAll).
    pub fn deactivate_all(&mut self) {
        for e in &mut self.fixtures {
            e.active = false;
        }
        self.dirty = true;
    }

    /// Whether the fixture named `name` exists and takes part in the next cycle.
    pub fn is_active(&self, name: &str) -> bool {
        self.find(name).is_some_and(|i| self.fixtures[i].active)
    }

    /// Whether a fixture of that name exists.
    pub fn contains(&self, name: &str) -> bool {
        self.find(name).is_some()
    }

    /// The fixtures' names, in insertion order.
    pub fn names(&self) -> impl Iterator<Item = &str> + '_ {
        self.fixtures.iter().map(|e| &*e.name)
    }

    /// The fixture named `name`, if it is a `T`.
    pub fn get<T: Fixture + 'static>(&self, name: &str) -> Option<&T> {
        let i = self.find(name)?;
        (*self.fixtures[i].fixture).as_any().downcast_ref()
    }

    /// The fixture named `name`, if it is a `T`, to change its parameters between cycles.
    pub fn get_mut<T: Fixture + 'static>(&mut self, name: &str) -> Option<&mut T> {
        let i = self.find(name)?;
        (*self.fixtures[i].fixture).as_any_mut().downcast_mut()
    }

    /// Where the fixture's rows and slacks sat in the last cycle, or `None` if it did not take part.
    pub fn placement(&self, name: &str) -> Option<Placement> {
        let e = &self.fixtures[self.find(name)?];
        e.slot.in_cycle.then(|| e.slot.placement())
    }

    /// Runs one cycle of period `dt` seconds and returns its command (see the type's docs).
    ///
    /// The two parts of the cycle are timed apart with [`Instant`] (no allocation): the command's
    /// [`fill_time`](Command::fill_time) covers the state checks, the counting pass and every fixture's
    /// `update_data` with the checks of its rows; its [`solve_time`](Command::solve_time) covers the
    /// optimizer's solve. Each is zero when the cycle stopped before that part.
    pub fn step(&mut self, dt: f64) -> &Command {
        let Controller {
            optimizer,
            state,
            mode,
            fixtures,
            command,
            layout,
            dirty,
            limits,
            multipliers,
        } = self;
        multipliers.clear();
        command.dt = dt;
        command.mode = *mode;
        command.report.clear();
        command.objective = 0.0;
        command.iterations = 0;
        command.fill_time = Duration::ZERO;
        command.solve_time = Duration::ZERO;
        for e in fixtures.iter_mut() {
            e.slot.in_cycle = false;
        }
        if command::valid_period(dt) {
            let fill_start = Instant::now();
            let mut cycle = cycle::Cycle {
                optimizer: &mut *optimizer,
                state: &mut *state,
                mode: *mode,
                dt,
                fixtures: &mut fixtures[..],
                command: &mut *command,
                layout: &mut *layout,
                dirty: &mut *dirty,
                limits: *limits,
                multipliers: &mut *multipliers,
            };
            let filled = cycle.fill();
            cycle.command.fill_time = fill_start.elapsed();
            if let Err(outcome) = filled.and_then(|()| cycle.solve()) {
                cycle.command.stop(outcome);
            }
        } else {
            command.stop(CycleStatus::InvalidPeriod);
        }
        cycle::record_command(state, command);
        command
    }
}

/// Runs a fixture's `initialize` inside the panic guard; an error or a panic is an [`Error::Fixture`]
/// naming it.
fn initialize(name: &Arc<str>, fixture: &mut dyn Fixture, state: &State) -> Result<(), Error> {
    let failed = match guarded(|| fixture.initialize(state)) {
        Some(Ok(())) => return Ok(()),
        Some(Err(error)) => error,
        None => Error::FixturePanicked("initialize"),
    };
    Err(Error::Fixture {
        fixture: Arc::clone(name),
        source: Box::new(failed),
    })
}

/// Drops a fixture the controller let go of inside the panic guard.
fn drop_guarded(name: &Arc<str>, fixture: Box<dyn AnyFixture>) -> Result<(), Error> {
    guarded(move || drop(fixture)).ok_or_else(|| Error::Fixture {
        fixture: Arc::clone(name),
        source: Box::new(Error::FixturePanicked("drop")),
    })
}
