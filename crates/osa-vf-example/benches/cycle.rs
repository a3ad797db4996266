//! A full controller cycle (fill + solve) for the example's fixture sets, one benchmark per scenario file in
//! `examples/scenarios/*.json`.
//!
//! Each scenario's controller is built as the example builds it ([`Simulation::new`]: the Panda, the state,
//! the scenario's fixtures, the native solver) and run in closed loop to the middle of the scenario. From
//! there every benchmark iteration is one cycle of the real loop: the operator's target and hand are set,
//! `Controller::step` runs, and the command is applied (q += dq, forward kinematics and Jacobian
//! recomputed), so the Jacobian and the rows move from one iteration to the next as in the example. Only
//! the timed part differs between the groups:
//!
//! - `cycle/step`: the wall time of `Controller::step` (fill + solve);
//! - `cycle/fill`: the command's `fill_time` (state checks, every fixture's rows and their checks);
//! - `cycle/solve`: the command's `solve_time` (the optimizer's solve).
//!
//! Every `WINDOW` cycles the joints go back to the mid-scenario snapshot (the controller and its warm start
//! stay), so however many iterations criterion asks for, the cycles stay within the same 0.5 s of the
//! scenario. The conflict scenario fails safe every cycle (its two planes contradict), so its arm holds
//! still and its solve is the proof of the contradiction.
//!
//! `cargo bench -p osa-vf-example --bench cycle` (`-- --quick` for a short run)

use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::time::Duration;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use osa_vf_example::sim::Snapshot;
use osa_vf_example::{RunOptions, Scenario, Simulation};
use saw_controllers::Command;

/// Cycles run from the snapshot before going back to it (0.5 s of a 1 ms scenario).
const WINDOW: usize = 500;

/// The scenario files, by name.
fn scenarios() -> Vec<Scenario> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/scenarios");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.expect("a directory entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .collect();
    files.sort();
    files
        .iter()
        .map(|p| Scenario::load(p.to_str().expect("a UTF-8 path")).expect("a valid scenario"))
        .collect()
}

/// The scenario's simulation, run to its middle, and the snapshot there.
fn mid_scenario(scenario: &Scenario) -> (Simulation<'_>, Snapshot) {
    let mut sim = Simulation::new(scenario, &RunOptions::default()).expect("the scenario builds");
    sim.advance(scenario.cycles / 2).expect("the scenario runs");
    let snapshot = sim.snapshot();
    (sim, snapshot)
}

/// Runs `iters` closed-loop cycles and sums what `timed` reads off each (the step's wall time and its
/// command).
fn cycles(
    sim: &mut Simulation<'_>,
    snapshot: &Snapshot,
    iters: u64,
    timed: fn(Duration, &Command) -> Duration,
) -> Duration {
    let mut total = Duration::ZERO;
    for _ in 0..iters {
        if sim.cycle() >= snapshot.cycle() + WINDOW {
            sim.restore(snapshot).expect("the snapshot restores");
        }
        sim.set_inputs();
        let step = sim.step();
        total += timed(step, black_box(sim.controller().command()));
        sim.apply().expect("the kinematics update");
    }
    total
}

fn bench_group(c: &mut Criterion, name: &str, timed: fn(Duration, &Command) -> Duration) {
    let scenarios = scenarios();
    let mut group = c.benchmark_group(format!("cycle/{name}"));
    for scenario in &scenarios {
        let (mut sim, snapshot) = mid_scenario(scenario);
        group.bench_function(BenchmarkId::from_parameter(&scenario.name), |b| {
            b.iter_custom(|iters| cycles(&mut sim, &snapshot, iters, timed))
        });
    }
    group.finish();
}

fn step(c: &mut Criterion) {
    bench_group(c, "step", |step, _| step);
}

fn fill(c: &mut Criterion) {
    bench_group(c, "fill", |_, command| command.fill_time());
}

fn solve(c: &mut Criterion) {
    bench_group(c, "solve", |_, command| command.solve_time());
}

criterion_group! {
    name = cycle;
    config = Criterion::default()
        .sample_size(50)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2));
    targets = step, fill, solve
}
criterion_main!(cycle);
