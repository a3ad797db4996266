//! One cycle of the [`Controller`](super::Controller): check the state, size, allocate and fill the tableau,
//! solve, and turn the solution into the command; every fixture callback and every optimizer call inside the
//! panic guard.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::Arc;
use std::time::Instant;

use nmr_control_optimizer::{Constraint, ControlOptimizer};

use super::checks::{check_block, check_reads};
use super::force::Multipliers;
use super::limits::{SizeLimits, SizeSum};
use super::scale::name_badly_scaled;
use super::{
    BLOCKED_RECOVERY_TOLERANCE, BlockedRecovery, Command, Conflict, CycleStatus, Entry,
    LocalConstraint,
};
use crate::{Context, Error, Mode, State};

/// Runs `f`, or `None` if it panicked. Every call into a fixture and into the optimizer goes through here, so
/// that a bug in either stops the cycle safely instead of taking the robot down.
pub(super) fn guarded<T>(f: impl FnOnce() -> T) -> Option<T> {
    catch_unwind(AssertUnwindSafe(f)).ok()
}

fn fixture_failed(e: &Entry, error: Error) -> CycleStatus {
    CycleStatus::FixtureFailed {
        fixture: Arc::clone(&e.name),
        error,
    }
}

/// What one cycle works on (the controller's parts, borrowed apart).
pub(super) struct Cycle<'a> {
    pub(super) optimizer: &'a mut ControlOptimizer,
    pub(super) state: &'a mut State,
    pub(super) mode: Mode,
    pub(super) dt: f64,
    pub(super) fixtures: &'a mut [Entry],
    pub(super) command: &'a mut Command,
    pub(super) layout: &'a mut u64,
    pub(super) dirty: &'a mut bool,
    pub(super) limits: SizeLimits,
    pub(super) multipliers: &'a mut Multipliers,
}

impl Cycle<'_> {
    /// The first part of the cycle: check the state, count, allocate and fill the tableau. `Err` carries
    /// the outcome of a safe stop.
    pub(super) fn fill(&mut self) -> Result<(), CycleStatus> {
        let n = self.command.x.len();
        if self.optimizer.num_vars() != n {
            return Err(CycleStatus::OptimizerMisuse(
                nmr_control_optimizer::Error::Protocol(
                    "the optimizer's number of variables changed under the controller",
                ),
            ));
        }
        if self.state.commanded_velocities().len() != n {
            // A state replaced through `state_mut`: its last command is unknown, take it as no motion.
            self.state.set_commanded_velocities(&vec![0.0; n]);
        }
        self.state.update_offsets();
        self.resolve_and_check()?;
        let total = self.count()?;
        let optimizer = &mut *self.optimizer;
        if guarded(|| optimizer.allocate_sizes(total)).is_none() {
            *self.dirty = true;
            return Err(CycleStatus::OptimizerPanicked("allocate"));
        }
        self.optimizer.reset_indices();
        // Room for the report: every constraint of the tableau could be in a certificate.
        let worst = total.inequality_rows + total.equality_rows + 2 * total.slacks;
        let conflicts = &mut self.command.report.conflicts;
        if conflicts.capacity() < worst {
            conflicts.reserve(worst);
        }
        self.fill_blocks()
    }

    /// Resolves the fixtures' names again when the store's layout changed (set-up work, may allocate) and
    /// for the active fixtures that failed to before (their error is the cycle's outcome), then checks the
    /// state each active fixture reads.
    fn resolve_and_check(&mut self) -> Result<(), CycleStatus> {
        let state = &*self.state;
        if state.layout() != *self.layout {
            for e in self.fixtures.iter_mut() {
                let fixture = &mut e.fixture;
                e.initialized = matches!(guarded(|| fixture.initialize(state)), Some(Ok(())));
            }
            *self.layout = state.layout();
        }
        for e in self.fixtures.iter_mut().filter(|e| e.active) {
            if !e.initialized {
                let fixture = &mut e.fixture;
                match guarded(|| fixture.initialize(state)) {
                    Some(Ok(())) => e.initialized = true,
                    Some(Err(err)) => return Err(fixture_failed(e, err)),
                    None => return Err(fixture_failed(e, Error::FixturePanicked("initialize"))),
                }
            }
            let fixture = &e.fixture;
            match guarded(|| check_reads(state, fixture.reads())) {
                Some(Ok(())) => {}
                Some(Err(err)) => return Err(fixture_failed(e, err)),
                None => return Err(fixture_failed(e, Error::FixturePanicked("reads"))),
            }
        }
        Ok(())
    }

    /// The counting pass: every active fixture's size, summed in checked arithmetic within the limits.
    /// Forgets the solver's warm start when a size or the set of fixtures changed.
    fn count(&mut self) -> Result<nmr_control_optimizer::BlockSize, CycleStatus> {
        let state = &*self.state;
        let mut changed = std::mem::take(self.dirty);
        let mut sum = SizeSum::default();
        for e in self.fixtures.iter_mut() {
            let now = if e.active {
                let fixture = &e.fixture;
                let counted = match guarded(|| fixture.size(state)) {
                    Some(size) => sum.add(size, self.limits).map(|()| size),
                    None => Err(Error::FixturePanicked("size")),
                };
                match counted {
                    Ok(size) => Some(size),
                    Err(err) => {
                        e.last_size = None;
                        return Err(fixture_failed(e, err));
                    }
                }
            } else {
                None
            };
            changed |= now != e.last_size;
            e.last_size = now;
            e.slot.in_cycle = e.active;
            e.slot.size = now.unwrap_or_default();
        }
        if changed {
            self.optimizer.solver_mut().forget_warm_start();
        }
        Ok(sum.total)
    }

    /// The filling pass: each active fixture's block, filled by its `update_data`, then checked.
    fn fill_blocks(&mut self) -> Result<(), CycleStatus> {
        let ctx = Context::new(self.state, self.mode, self.dt);
        for e in self.fixtures.iter_mut().filter(|e| e.active) {
            let optimizer = &mut *self.optimizer;
            e.slot.objective = optimizer.objective_index();
            e.slot.inequality = optimizer.inequality_index();
            e.slot.equality = optimizer.equality_index();
            e.slot.slack = optimizer.slack_index();
            let size = e.slot.size;
            let mut block = match guarded(move || optimizer.block(size)) {
                Some(Ok(b)) => b,
                Some(Err(err)) => return Err(fixture_failed(e, Error::Optimizer(err))),
                None => {
                    *self.dirty = true;
                    return Err(CycleStatus::OptimizerPanicked("block"));
                }
            };
            let fixture = &mut e.fixture;
            match guarded(|| fixture.update_data(&ctx, &mut block)) {
                Some(Ok(())) => {}
                Some(Err(err)) => return Err(fixture_failed(e, err)),
                None => return Err(fixture_failed(e, Error::FixturePanicked("update_data"))),
            }
            if let Err(err) = check_block(&block) {
                return Err(fixture_failed(e, err));
            }
        }
        Ok(())
    }

    /// The second part of the cycle: solve the filled tableau (timed into the command's `solve_time`) and
    /// turn the solution into the command. `Err` carries the outcome of a safe stop.
    pub(super) fn solve(&mut self) -> Result<(), CycleStatus> {
        let n = self.optimizer.num_vars();
        let optimizer = &mut *self.optimizer;
        let solve_start = Instant::now();
        let solved = guarded(|| optimizer.solve().map(|_| ()));
        self.command.solve_time = solve_start.elapsed();
        match solved {
            Some(Ok(())) => {}
            Some(Err(err)) => return Err(CycleStatus::OptimizerMisuse(err)),
            None => {
                // Start the next solve cold: the warm start may be what the solver tripped on.
                *self.dirty = true;
                return Err(CycleStatus::OptimizerPanicked("solve"));
            }
        }
        let solution = self.optimizer.solution();
        let command = &mut *self.command;
        command.iterations = solution.iterations;
        if !solution.status.is_optimal() {
            for c in &solution.conflicting {
                if let Some(conflict) = owner(self.fixtures, n, *c) {
                    command.report.conflicts.push(conflict);
                }
            }
            if command.report.conflicts.is_empty() {
                // No certificate (an iteration limit, a numerical failure): name by the rows' scale.
                name_badly_scaled(self.optimizer, self.fixtures, &mut command.report);
            }
            return Err(CycleStatus::SolverFailed(solution.status));
        }
        let z = solution.x.as_ref();
        if z.nrows() < n || (0..z.nrows()).any(|i| !z[i].is_finite()) {
            name_badly_scaled(self.optimizer, self.fixtures, &mut command.report);
            return Err(CycleStatus::NonFiniteSolution);
        }
        for i in 0..n {
            command.x[i] = z[i];
        }
        command.slacks.clear();
        command.slacks.extend((n..z.nrows()).map(|i| z[i]));
        command.objective = solution.objective;
        self.multipliers.record(solution);
        self.find_blocked_recoveries()?;
        if self.command.report.blocked.len() >= 2 {
            let again = Instant::now();
            self.name_blocking_conflict();
            self.command.solve_time += again.elapsed();
        }
        self.command.outcome = CycleStatus::Ok;
        Ok(())
    }

    /// After an optimal solve: lists the fixtures whose recovery slack stayed at its limit. A fixture's
    /// `recovery_slack` that panics or names a slack beyond its block fails the cycle, naming it.
    fn find_blocked_recoveries(&mut self) -> Result<(), CycleStatus> {
        let n = self.optimizer.num_vars();
        let limits = self.optimizer.slack_limits();
        let z = self.optimizer.solution().x.as_ref();
        let blocked = &mut self.command.report.blocked;
        for (position, e) in self.fixtures.iter().enumerate() {
            let size = e.slot.size;
            if !e.slot.in_cycle || size.slacks == 0 {
                continue;
            }
            let fixture = &e.fixture;
            let j = match guarded(|| fixture.recovery_slack(size)) {
                Some(None) => continue,
                Some(Some(j)) if j < size.slacks => j,
                Some(Some(j)) => {
                    let error = Error::SizeMismatch {
                        what: "recovery slack index (the block's slacks)",
                        expected: size.slacks,
                        found: j,
                    };
                    return Err(fixture_failed(e, error));
                }
                None => {
                    return Err(fixture_failed(e, Error::FixturePanicked("recovery_slack")));
                }
            };
            let k = e.slot.slack + j;
            let (value, limit) = (z[n + k], limits[k]);
            if limit > 0.0 && value >= limit * (1.0 - BLOCKED_RECOVERY_TOLERANCE) {
                blocked.push(BlockedRecovery {
                    fixture: Arc::clone(&e.name),
                    position,
                    slack: k,
                    value,
                    limit,
                });
            }
        }
        Ok(())
    }

    /// Two or more recoveries are blocked: solves the tableau once more with their recovery slacks fixed at
    /// 0 (their push-outs made hard) and, if that is contradictory, reports its certificate as the conflict.
    /// The limits are restored afterwards; the command stands whatever this solve does (the optimizer's
    /// solution is then this solve's).
    fn name_blocking_conflict(&mut self) {
        let n = self.optimizer.num_vars();
        let optimizer = &mut *self.optimizer;
        let report = &mut self.command.report;
        let fix_at = |optimizer: &mut ControlOptimizer, zero: bool| {
            for b in &report.blocked {
                let limit = if zero { 0.0 } else { b.limit };
                // In range: the slack was read from this tableau.
                let _ = optimizer.set_slack_limit(b.slack, limit);
            }
        };
        fix_at(optimizer, true);
        match guarded(|| optimizer.solve().map(|s| s.status.is_optimal())) {
            Some(Ok(false)) => {
                for c in &optimizer.solution().conflicting {
                    if let Some(conflict) = owner(self.fixtures, n, *c) {
                        report.conflicts.push(conflict);
                    }
                }
            }
            Some(_) => {}
            None => *self.dirty = true,
        }
        fix_at(optimizer, false);
        // The next cycle must not start from this solve's active set (the slacks' bounds differ there).
        optimizer.solver_mut().forget_warm_start();
    }
}

/// Writes the cycle's command into the state as the last command (its joint velocities; zero on a safe
/// stop), for the next cycle's fixtures.
pub(super) fn record_command(state: &mut State, command: &Command) {
    let v = state.commanded_velocities_mut();
    if v.len() != command.x.len() {
        v.clear();
        v.resize(command.x.len(), 0.0);
    }
    for (c, q) in v.iter_mut().zip(command.joint_velocities()) {
        *c = q;
    }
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
