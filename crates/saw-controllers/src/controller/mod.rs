//! [`Controller`]: the fail-safe per-cycle loop over the fixtures (upstream's mtsVFController, made safe).

mod command;
mod report;

use std::any::Any;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::Arc;
use std::time::{Duration, Instant};

use nmr_control_optimizer::{Block, BlockSize, Constraint, ControlOptimizer, Problem, Settings};

pub use command::{Command, CycleStatus};
pub use report::{Conflict, LocalConstraint, Placement, Report};

use crate::{Context, Error, Fixture, Mode, Reads, State};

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
/// offset kinematics, check the state each fixture [`reads`](Fixture::reads) for non-finite values, reset,
/// reserve each fixture's [`size`](Fixture::size), allocate (storage reused when the sizes are unchanged),
/// reset, hand each fixture its [`Block`] to [`update_data`](Fixture::update_data) and check the rows it
/// wrote, then solve. z = [x; s]: the x columns are the motion variables in the units of the controller's
/// [`Mode`]; the slack columns follow, each active fixture owning a contiguous range in insertion order.
///
/// Fail-safe: when anything goes wrong (a fixture's state or rows hold NaN, a fixture returns an error or
/// panics in `size` or `update_data`, the solver finds a contradiction, the optimizer rejects the tableau
/// or its solver panics),
/// the command is x = 0 (no motion), its
/// [`CycleStatus`] says why, and on a contradiction its [`Report`] names the fixtures whose rows conflict
/// (mapped back from the solver's certificate). The command is never NaN.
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

    fn from_optimizer(optimizer: ControlOptimizer, mode: Mode, state: State) -> Self {
        let layout = state.layout();
        Controller {
            command: Command::new(optimizer.num_vars(), mode),
            optimizer,
            state,
            mode,
            fixtures: Vec::new(),
            layout,
            dirty: true,
        }
    }

    /// Number of motion variables (the length of the command's x).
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

    /// The state, to update in place before a cycle (joint positions, measured kinematics, sensors).
    /// Objects may also be added; fixtures re-resolve their names on the next cycle when the store's layout
    /// changes.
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

    /// Adds an active fixture named `name` after the others. Its names are resolved against the state now;
    /// the error names a missing kinematics or sensor. A name already used is an error.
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
        fixture.initialize(&self.state)?;
        self.fixtures.push(Entry {
            name: Arc::from(name),
            fixture: Box::new(fixture),
            active: true,
            initialized: true,
            last_size: None,
            slot: Slot::default(),
        });
        self.dirty = true;
        Ok(())
    }

    /// Replaces the fixture named `name`, keeping its position and its activity. The new fixture is
    /// initialised first; on error the old one stays.
    pub fn replace(
        &mut self,
        name: &str,
        mut fixture: impl Fixture + 'static,
    ) -> Result<(), Error> {
        let i = self.find_or_err(name)?;
        fixture.initialize(&self.state)?;
        let e = &mut self.fixtures[i];
        e.fixture = Box::new(fixture);
        e.initialized = true;
        self.dirty = true;
        Ok(())
    }

    /// Adds the fixture, or replaces the one of that name.
    pub fn insert(&mut self, name: &str, fixture: impl Fixture + 'static) -> Result<(), Error> {
        if self.find(name).is_some() {
            self.replace(name, fixture)
        } else {
            self.add(name, fixture)
        }
    }

    /// Removes the fixture named `name`.
    pub fn remove(&mut self, name: &str) -> Result<(), Error> {
        let i = self.find_or_err(name)?;
        self.fixtures.remove(i);
        self.dirty = true;
        Ok(())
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
        } = self;
        command.dt = dt;
        command.mode = *mode;
        command.report.conflicts.clear();
        command.objective = 0.0;
        command.iterations = 0;
        command.fill_time = Duration::ZERO;
        command.solve_time = Duration::ZERO;
        for e in fixtures.iter_mut() {
            e.slot.in_cycle = false;
        }
        if !command::valid_period(dt) {
            command.stop(CycleStatus::InvalidPeriod);
            return command;
        }
        let fill_start = Instant::now();
        let filled = fill_tableau(
            optimizer, state, *mode, dt, fixtures, command, layout, dirty,
        );
        command.fill_time = fill_start.elapsed();
        if let Err(outcome) =
            filled.and_then(|()| solve_tableau(optimizer, fixtures, command, dirty))
        {
            command.stop(outcome);
        }
        command
    }
}

/// Checks the state a fixture reads.
fn check_reads(state: &State, reads: Reads<'_>) -> Result<(), Error> {
    for &k in reads.kinematics {
        let kin = state.get_kinematics(k).ok_or(Error::NotInitialized)?;
        if !kin.is_finite() {
            return Err(Error::NonFiniteKinematics(k));
        }
        if let Some(js) = state.joint_state_of(k)
            && !js.is_finite()
        {
            return Err(Error::NonFiniteKinematics(k));
        }
    }
    for &j in reads.joint_states {
        let js = state.get_joint_state(j).ok_or(Error::NotInitialized)?;
        if !js.is_finite() {
            return Err(Error::NonFiniteJointState(j));
        }
    }
    for &s in reads.sensors {
        let sv = state.get_sensor(s).ok_or(Error::NotInitialized)?;
        if !sv.is_finite() {
            return Err(Error::NonFiniteSensor(s));
        }
    }
    Ok(())
}

/// Whether every entry of the view is finite, by contiguous columns: v * 0 is 0 for a finite v and NaN
/// otherwise, so one branch-free pass decides (element indexing through the view costs more than the check).
fn view_is_finite(m: faer::MatRef<'_, f64>) -> bool {
    let mut acc = 0.0;
    for j in 0..m.ncols() {
        let col = m.col(j);
        match col.try_as_col_major() {
            Some(c) => {
                for v in c.as_slice() {
                    acc += v * 0.0;
                }
            }
            None => {
                for i in 0..col.nrows() {
                    acc += col[i] * 0.0;
                }
            }
        }
    }
    acc == 0.0
}

/// Checks the rows of one part of a block.
fn check_rows(part: &'static str, rows: &nmr_control_optimizer::Rows<'_>) -> Result<(), Error> {
    let x = rows.x.as_ref();
    let s = rows.slack.as_ref();
    let rhs = rows.rhs.as_ref();
    let (n, k) = (x.ncols(), s.ncols());
    if view_is_finite(x) && view_is_finite(s) && view_is_finite(rhs.as_mat()) {
        return Ok(());
    }
    // Something is not finite: find the first entry in row order.
    for i in 0..rhs.nrows() {
        for j in 0..n {
            if !x[(i, j)].is_finite() {
                return Err(Error::NonFiniteRow {
                    part,
                    row: i,
                    col: j,
                });
            }
        }
        for j in 0..k {
            if !s[(i, j)].is_finite() {
                return Err(Error::NonFiniteRow {
                    part,
                    row: i,
                    col: n + j,
                });
            }
        }
        if !rhs[i].is_finite() {
            return Err(Error::NonFiniteRow {
                part,
                row: i,
                col: n + k,
            });
        }
    }
    Ok(())
}

/// Checks everything a fixture wrote.
fn check_block(block: &Block<'_>) -> Result<(), Error> {
    check_rows("objective", &block.objective)?;
    check_rows("inequality", &block.inequality)?;
    check_rows("equality", &block.equality)?;
    let costs = block.slack_costs.as_ref();
    for j in 0..costs.nrows() {
        if !costs[j].is_finite() {
            return Err(Error::NonFiniteRow {
                part: "slack costs",
                row: j,
                col: 0,
            });
        }
    }
    let limits = block.slack_limits.as_ref();
    for j in 0..limits.nrows() {
        let l = limits[j];
        if l.is_nan() || l < 0.0 {
            return Err(Error::NonFiniteRow {
                part: "slack limits",
                row: j,
                col: 0,
            });
        }
    }
    Ok(())
}

fn fixture_failed(e: &Entry, error: Error) -> CycleStatus {
    CycleStatus::FixtureFailed {
        fixture: Arc::clone(&e.name),
        error,
    }
}

/// The first part of the cycle: check the state, count, allocate and fill the tableau. `Err` carries the
/// outcome of a safe stop.
fn fill_tableau(
    optimizer: &mut ControlOptimizer,
    state: &mut State,
    mode: Mode,
    dt: f64,
    fixtures: &mut [Entry],
    command: &mut Command,
    layout: &mut u64,
    dirty: &mut bool,
) -> Result<(), CycleStatus> {
    if optimizer.num_vars() != command.x.len() {
        return Err(CycleStatus::OptimizerMisuse(
            nmr_control_optimizer::Error::Protocol(
                "the optimizer's number of variables changed under the controller",
            ),
        ));
    }
    state.update_offsets();
    // A store whose layout changed: every fixture resolves its names again (set-up work, may allocate).
    if state.layout() != *layout {
        for e in fixtures.iter_mut() {
            e.initialized = e.fixture.initialize(state).is_ok();
        }
        *layout = state.layout();
    }
    // Resolve again the active fixtures that failed to (their error is the cycle's outcome), then check the
    // state they read.
    for e in fixtures.iter_mut().filter(|e| e.active) {
        if !e.initialized {
            match e.fixture.initialize(state) {
                Ok(()) => e.initialized = true,
                Err(err) => return Err(fixture_failed(e, err)),
            }
        }
        if let Err(err) = check_reads(state, e.fixture.reads()) {
            return Err(fixture_failed(e, err));
        }
    }
    // Counting pass.
    let mut changed = std::mem::take(dirty);
    optimizer.reset_indices();
    for e in fixtures.iter_mut() {
        let now = if e.active {
            let fixture = &e.fixture;
            match catch_unwind(AssertUnwindSafe(|| fixture.size(state))) {
                Ok(size) => Some(size),
                Err(_) => {
                    e.last_size = None;
                    return Err(fixture_failed(e, Error::FixturePanicked("size")));
                }
            }
        } else {
            None
        };
        changed |= now != e.last_size;
        e.last_size = now;
        e.slot.in_cycle = e.active;
        e.slot.size = now.unwrap_or_default();
        optimizer.reserve_space(e.slot.size);
    }
    optimizer.allocate();
    optimizer.reset_indices();
    if changed {
        optimizer.solver_mut().forget_warm_start();
    }
    // Room for the report: every constraint of the tableau could be in a certificate.
    let worst =
        optimizer.inequality_rows() + optimizer.equality_rows() + 2 * optimizer.num_slacks();
    if command.report.conflicts.capacity() < worst {
        command.report.conflicts.reserve(worst);
    }
    // Filling pass.
    let ctx = Context { state, mode, dt };
    for e in fixtures.iter_mut().filter(|e| e.active) {
        e.slot.objective = optimizer.objective_index();
        e.slot.inequality = optimizer.inequality_index();
        e.slot.equality = optimizer.equality_index();
        e.slot.slack = optimizer.slack_index();
        let mut block = match optimizer.block(e.slot.size) {
            Ok(b) => b,
            Err(err) => return Err(CycleStatus::OptimizerMisuse(err)),
        };
        let fixture = &mut e.fixture;
        match catch_unwind(AssertUnwindSafe(|| fixture.update_data(&ctx, &mut block))) {
            Ok(Ok(())) => {}
            Ok(Err(err)) => return Err(fixture_failed(e, err)),
            Err(_) => return Err(fixture_failed(e, Error::FixturePanicked("update_data"))),
        }
        if let Err(err) = check_block(&block) {
            return Err(fixture_failed(e, err));
        }
    }
    Ok(())
}

/// The second part of the cycle: solve the filled tableau (timed into the command's `solve_time`) and turn
/// the solution into the command. `Err` carries the outcome of a safe stop.
fn solve_tableau(
    optimizer: &mut ControlOptimizer,
    fixtures: &[Entry],
    command: &mut Command,
    dirty: &mut bool,
) -> Result<(), CycleStatus> {
    let n = optimizer.num_vars();
    // A panic inside the solver (a bug) must not take the robot down with it: stop safely and start the
    // next solve cold.
    let solve_start = Instant::now();
    let solved = catch_unwind(AssertUnwindSafe(|| optimizer.solve().map(|_| ())));
    command.solve_time = solve_start.elapsed();
    match solved {
        Ok(Ok(())) => {}
        Ok(Err(err)) => return Err(CycleStatus::OptimizerMisuse(err)),
        Err(_) => {
            *dirty = true;
            return Err(CycleStatus::OptimizerMisuse(
                nmr_control_optimizer::Error::Protocol("the solver panicked"),
            ));
        }
    }
    let solution = optimizer.solution();
    command.iterations = solution.iterations;
    if !solution.status.is_optimal() {
        for c in &solution.conflicting {
            if let Some(conflict) = owner(fixtures, n, *c) {
                command.report.conflicts.push(conflict);
            }
        }
        return Err(CycleStatus::SolverFailed(solution.status));
    }
    let z = solution.x.as_ref();
    if z.nrows() < n || (0..z.nrows()).any(|i| !z[i].is_finite()) {
        return Err(CycleStatus::NonFiniteSolution);
    }
    for i in 0..n {
        command.x[i] = z[i];
    }
    command.slacks.clear();
    command.slacks.extend((n..z.nrows()).map(|i| z[i]));
    command.objective = solution.objective;
    command.outcome = CycleStatus::Ok;
    Ok(())
}

/// The fixture owning constraint `c` of the tableau, with the constraint numbered within its block.
/// Bounds on x (never finite in the controller's tableau) have no owner.
fn owner(fixtures: &[Entry], n: usize, c: Constraint) -> Option<Conflict> {
    fixtures
        .iter()
        .enumerate()
        .filter(|(_, e)| e.slot.in_cycle)
        .find_map(|(position, e)| {
            let p = e.slot.placement();
            let local = match c {
                Constraint::Inequality(i) if p.inequality.contains(&i) => {
                    LocalConstraint::Inequality(i - p.inequality.start)
                }
                Constraint::Equality(i) if p.equality.contains(&i) => {
                    LocalConstraint::Equality(i - p.equality.start)
                }
                Constraint::Lower(j) if j >= n && p.slacks.contains(&(j - n)) => {
                    LocalConstraint::SlackLower(j - n - p.slacks.start)
                }
                Constraint::Upper(j) if j >= n && p.slacks.contains(&(j - n)) => {
                    LocalConstraint::SlackUpper(j - n - p.slacks.start)
                }
                _ => return None,
            };
            Some(Conflict {
                fixture: Arc::clone(&e.name),
                position,
                constraint: local,
            })
        })
}
