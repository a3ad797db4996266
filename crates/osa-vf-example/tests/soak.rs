//! The soak: many cycles of the example's simulated Panda (the teleoperation scenario through
//! [`Simulation`]) while fixtures are added, replaced, activated, deactivated and removed at random times,
//! the target jumps, the force sensor spikes and NaN is injected into the state now and then.
//!
//! Checked every cycle: no panic; every OK cycle's command is finite and satisfies every row of its tableau
//! (A z >= b, E z = f, 0 <= s <= l, to a tolerance relative to the row's size); every other cycle commands
//! exactly no motion and names its culprit (the failing fixture, the conflicting fixtures of a
//! contradiction, or the badly scaled fixtures of an iteration limit or a numerical failure). Checked over the run: no allocation in a controller cycle after warm-up except in the
//! cycles that add or replace a fixture (counting allocator); live heap bytes within a band during the run
//! and, back in the warm-up's configuration at the end, exactly those after warm-up (memory flat).
//!
//! Short run in the normal test command (`SOAK_CYCLES`, default 20 000). The full run:
//!
//! ```sh
//! SOAK_CYCLES=1000000 cargo test --release -p osa-vf-example --test soak -- --nocapture
//! ```
//!
//! It prints the time, the cycles by status and the peak live bytes.

use std::alloc::{GlobalAlloc, Layout, System};
use std::backtrace::Backtrace;
use std::cell::Cell;
use std::sync::Mutex;
use std::sync::atomic::{AtomicIsize, AtomicUsize, Ordering};
use std::time::Instant;

use nalgebra::{DMatrix, DVector, Vector3};
use osa_vf_example::sim::status_label;
use osa_vf_example::{RunOptions, Scenario, Simulation};
use saw_controllers::fixtures::{
    CartesianRows, Damping, JointAccelerationLimits, JointPosition, Plane, Polytope,
    SensorCompliance, Sphere,
};
use saw_controllers::{
    Command, ConstantFixture, Controller, CycleStatus, Fixture, VfData, VfDataPiece,
};

// ---- the counting allocator: allocations of the counting thread, live bytes of the process ----

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);
static LIVE: AtomicIsize = AtomicIsize::new(0);
static PEAK: AtomicIsize = AtomicIsize::new(0);
thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    /// Record a backtrace of the next counted allocation (armed in the steady cycles).
    static TRACE: Cell<bool> = const { Cell::new(false) };
    /// Inside the allocator's own recording (its allocations are neither counted nor traced).
    static RECORDING: Cell<bool> = const { Cell::new(false) };
}

/// The backtrace of the first allocation in a steady cycle, to say where it came from (captured, not
/// resolved: the symbols are read only when the failure is printed).
static FIRST_STEADY: Mutex<Option<Backtrace>> = Mutex::new(None);

fn grew(bytes: isize) {
    let now = LIVE.fetch_add(bytes, Ordering::Relaxed) + bytes;
    PEAK.fetch_max(now, Ordering::Relaxed);
}

fn note() {
    if RECORDING.try_with(|r| r.get()).unwrap_or(true) {
        return;
    }
    if COUNTING.try_with(|c| c.get()).unwrap_or(false) {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        if TRACE.try_with(|t| t.replace(false)).unwrap_or(false) {
            RECORDING.with(|r| r.set(true));
            let trace = Backtrace::force_capture();
            if let Ok(mut first) = FIRST_STEADY.lock() {
                first.get_or_insert(trace);
            }
            RECORDING.with(|r| r.set(false));
        }
    }
}

// SAFETY: every call is forwarded to the system allocator with the caller's arguments; only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note();
        grew(layout.size() as isize);
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note();
        grew(layout.size() as isize);
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        LIVE.fetch_sub(layout.size() as isize, Ordering::Relaxed);
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note();
        grew(new_size as isize - layout.size() as isize);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Allocations made by `f` on this thread.
fn counted<T>(f: impl FnOnce() -> T) -> (T, usize) {
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    COUNTING.with(|c| c.set(true));
    let out = f();
    COUNTING.with(|c| c.set(false));
    (out, ALLOCATIONS.load(Ordering::Relaxed) - before)
}

// ---- a small deterministic PRNG (splitmix64) ----

struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
    fn chance(&mut self, p: f64) -> bool {
        self.unit() < p
    }
}

// ---- the fixtures the soak adds and takes away (the scenario's own stay, only toggled) ----

const POOL: [&str; 8] = [
    "soak floor",
    "soak ball",
    "soak box",
    "soak acceleration",
    "soak compliance",
    "soak damping",
    "soak posture",
    "soak soft",
];

/// A fresh instance of pool fixture `i`, its parameters drawn at random. `start` is the tool's start.
fn pool_fixture(i: usize, rng: &mut Rng, start: &Vector3<f64>, q0: &[f64]) -> Box<dyn Fixture> {
    let jitter = |rng: &mut Rng, s: f64| Vector3::new(rng.uniform(-s, s), rng.uniform(-s, s), 0.0);
    match i {
        0 => Box::new(
            Plane::new(
                "tool",
                Vector3::z(),
                Vector3::new(0.0, 0.0, 0.40 + rng.uniform(0.0, 0.03)),
            )
            .unwrap(),
        ),
        1 => Box::new(
            Sphere::outside(
                "tool",
                start + Vector3::new(0.0, 0.15, 0.0) + jitter(rng, 0.02),
                rng.uniform(0.01, 0.04),
            )
            .unwrap(),
        ),
        2 => Box::new(
            Polytope::aabb(
                "tool",
                start - Vector3::repeat(0.3 + rng.uniform(0.0, 0.1)),
                start + Vector3::repeat(0.3 + rng.uniform(0.0, 0.1)),
            )
            .unwrap(),
        ),
        3 => Box::new(
            JointAccelerationLimits::new(
                "arm",
                &[rng.uniform(5.0, 30.0); 7],
                &[-2.8, -1.7, -2.8, -3.0, -2.8, -0.01, -2.8],
                &[2.8, 1.7, 2.8, -0.07, 2.8, 3.7, 2.8],
            )
            .unwrap(),
        ),
        4 => Box::new(
            SensorCompliance::new(
                "tool",
                "force",
                CartesianRows::Linear,
                &[rng.uniform(0.0, 0.01); 3],
            )
            .unwrap(),
        ),
        5 => Box::new(Damping::new(7, rng.uniform(0.001, 0.05)).unwrap()),
        6 => Box::new(
            JointPosition::new("arm", q0)
                .unwrap()
                .with_weight(rng.uniform(0.001, 0.01))
                .unwrap(),
        ),
        _ => {
            // A softened joint-space box: |x_0| <= 0.001 + s with a slack of limit 0.01.
            let mut a = DMatrix::zeros(2, 7);
            a[(0, 0)] = 1.0;
            a[(1, 0)] = -1.0;
            let piece = VfDataPiece::new()
                .with_inequality(a, DVector::from_element(2, -0.001))
                .unwrap()
                .with_slack_index(0);
            let data = VfData::new("soft")
                .with_piece(piece)
                .with_slacks(&[rng.uniform(1.0, 100.0)], &[0.01])
                .unwrap();
            Box::new(ConstantFixture::new(data))
        }
    }
}

// ---- the checks of one cycle ----

/// Every row of the cycle's tableau holds at its command z = [x; s] (relative tolerance).
fn assert_within_rows(c: &Controller, k: usize) {
    let cmd = c.command();
    let opt = c.optimizer();
    let (x, s) = (cmd.x(), cmd.slacks());
    let z = |j: usize| if j < x.len() { x[j] } else { s[j - x.len()] };
    let tol = |b: f64, sum_abs: f64| 1e-6 * (1.0 + b.abs() + sum_abs);
    let (a, b) = (opt.inequality_matrix(), opt.inequality_vector());
    for i in 0..a.nrows() {
        let (mut v, mut m) = (0.0, 0.0);
        for j in 0..a.ncols() {
            v += a[(i, j)] * z(j);
            m += (a[(i, j)] * z(j)).abs();
        }
        assert!(
            v >= b[i] - tol(b[i], m),
            "cycle {k}: inequality {i}: {v} < {}",
            b[i]
        );
    }
    let (e, f) = (opt.equality_matrix(), opt.equality_vector());
    for i in 0..e.nrows() {
        let (mut v, mut m) = (0.0, 0.0);
        for j in 0..e.ncols() {
            v += e[(i, j)] * z(j);
            m += (e[(i, j)] * z(j)).abs();
        }
        assert!(
            (v - f[i]).abs() <= tol(f[i], m),
            "cycle {k}: equality {i}: {v} != {}",
            f[i]
        );
    }
    let limits = opt.slack_limits();
    for (j, &sj) in s.iter().enumerate() {
        assert!(
            sj >= -1e-9 && sj <= limits[j] + 1e-9 * (1.0 + limits[j]),
            "cycle {k}: slack {j} = {sj}"
        );
    }
}

/// Which way a cycle ended, for the final count.
#[derive(Default)]
struct Tally {
    by_label: [(&'static str, u64); 16],
    used: usize,
}

impl Tally {
    fn add(&mut self, label: &'static str) {
        if let Some(e) = self.by_label[..self.used].iter_mut().find(|e| e.0 == label) {
            e.1 += 1;
        } else if self.used < self.by_label.len() {
            self.by_label[self.used] = (label, 1);
            self.used += 1;
        }
    }
}

/// How often each fixture was named as a culprit, by status (the names are known up front; the rare new
/// pair is pushed outside the counted step).
struct Culprits {
    names: Vec<String>,
    by_status: Vec<(&'static str, usize, u64)>,
}

impl Culprits {
    fn add(&mut self, status: &'static str, name: &str) {
        let Some(i) = self.names.iter().position(|n| n == name) else {
            return;
        };
        match self
            .by_status
            .iter_mut()
            .find(|e| e.0 == status && e.1 == i)
        {
            Some(e) => e.2 += 1,
            None => self.by_status.push((status, i, 1)),
        }
    }
}

/// A non-OK cycle: no motion, and a culprit named (a fixture of the controller).
fn assert_named_safe_stop(c: &Controller, cmd: &Command, k: usize, culprits: &mut Culprits) {
    assert!(
        cmd.x().iter().all(|&v| v == 0.0),
        "cycle {k}: {:?}",
        cmd.x()
    );
    match cmd.outcome() {
        CycleStatus::FixtureFailed { fixture, .. } => {
            assert!(c.contains(fixture), "cycle {k}: unknown culprit {fixture}");
            culprits.add(status_label(cmd.outcome()), fixture);
        }
        // A contradiction names the fixtures of its certificate; an iteration limit or a numerical failure
        // the fixtures whose rows' scale stands out.
        CycleStatus::SolverFailed(status) => {
            let mut named = 0;
            for name in cmd.report().fixtures() {
                assert!(c.contains(name), "cycle {k}: unknown culprit {name}");
                culprits.add(status_label(cmd.outcome()), name);
                named += 1;
            }
            assert!(named > 0, "cycle {k}: {status} with no name");
        }
        other => panic!("cycle {k}: unexpected outcome {other}"),
    }
}

#[test]
fn soak() {
    let cycles: usize = std::env::var("SOAK_CYCLES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(20_000);
    let warm_up = 2_000.min(cycles / 2);
    let scenario = Scenario::load("teleoperation").unwrap();
    let mut sim = Simulation::new(&scenario, &RunOptions::default()).unwrap();
    let mut rng = Rng(0x50A4_2026);
    let q0 = sim.q().to_vec();
    let state = sim.controller().state();
    let tool_id = state.kinematics_id("tool").unwrap();
    let flange_id = state.kinematics_id("flange").unwrap();
    let target_id = state.kinematics_id("target").unwrap();
    let force_id = state.sensor_id("force").unwrap();
    let joints_id = state.joint_state_id("arm").unwrap();
    let start = state.kinematics(tool_id).position();
    let scenario_names: Vec<String> = sim.controller().names().map(String::from).collect();
    // Warm-up: every pool fixture in, so that the tableau has seen its largest size.
    for (i, name) in POOL.iter().enumerate() {
        let f = pool_fixture(i, &mut rng, &start, &q0);
        sim.controller_mut().add(*name, f).unwrap();
    }

    let mut tally = Tally::default();
    let mut culprits = Culprits {
        names: scenario_names
            .iter()
            .map(String::as_str)
            .chain(POOL)
            .map(String::from)
            .collect(),
        by_status: Vec::with_capacity(64),
    };
    let (mut steady_allocations, mut steady_cycles, mut excepted) = (0usize, 0usize, 0usize);
    let (mut blocked_cycles, mut held_cycles) = (0usize, 0usize);
    let mut worst_allocating_cycle: Option<(usize, usize)> = None;
    let (mut ops, mut nans, mut spikes, mut jumps) = (0usize, 0usize, 0usize, 0usize);
    let mut target_offset = Vector3::zeros();
    let mut live_after_warm_up = 0isize;
    let (mut live_min, mut live_max) = (isize::MAX, isize::MIN);
    let started = Instant::now();
    for k in 0..cycles {
        let mut structural = false;
        if k >= warm_up / 2 && rng.chance(0.004) {
            ops += 1;
            let c = sim.controller_mut();
            let i = rng.below(POOL.len());
            let name = POOL[i];
            match rng.below(5) {
                0 if !c.contains(name) => {
                    c.add(name, pool_fixture(i, &mut rng, &start, &q0)).unwrap();
                    structural = true;
                }
                1 if c.contains(name) => {
                    c.replace(name, pool_fixture(i, &mut rng, &start, &q0))
                        .unwrap();
                    structural = true;
                }
                2 if c.contains(name) => c.remove(name).unwrap(),
                3 => {
                    // Deactivate a pool or a scenario fixture.
                    let all = if rng.chance(0.5) {
                        name.to_string()
                    } else {
                        scenario_names[rng.below(scenario_names.len())].clone()
                    };
                    if c.contains(&all) {
                        c.deactivate(&all).unwrap();
                    }
                }
                _ => {
                    for n in scenario_names.iter().map(String::as_str).chain(POOL) {
                        if c.contains(n) && rng.chance(0.5) {
                            c.activate(n).unwrap();
                        }
                    }
                }
            }
        }
        sim.set_inputs();
        // Targets jump now and then, and stay where they jumped to for a while.
        if rng.chance(0.002) {
            jumps += 1;
            target_offset = Vector3::new(
                rng.uniform(-0.1, 0.1),
                rng.uniform(-0.1, 0.1),
                rng.uniform(-0.1, 0.1),
            );
        }
        let state = sim.controller_mut().state_mut();
        state.kinematics_mut(target_id).frame.translation.vector += target_offset;
        // Sensor noise, and spikes.
        let spike = rng.chance(0.003);
        spikes += usize::from(spike);
        let scale = if spike { 1e4 } else { 1.0 };
        let force = [
            scale * rng.uniform(-1.0, 1.0),
            scale * rng.uniform(-1.0, 1.0),
            scale * rng.uniform(-1.0, 1.0),
            0.0,
            0.0,
            0.0,
        ];
        state.sensor_mut(force_id).set_values(&force);
        // NaN (or an infinity) in one state object now and then; the next cycle's inputs overwrite it.
        if rng.chance(0.002) {
            nans += 1;
            let bad = if rng.chance(0.5) {
                f64::NAN
            } else {
                f64::INFINITY
            };
            match rng.below(4) {
                0 => state.joint_state_mut(joints_id).positions[rng.below(7)] = bad,
                1 => state.kinematics_mut(flange_id).jacobian[(rng.below(6), rng.below(7))] = bad,
                2 => state.kinematics_mut(target_id).frame.translation.vector[rng.below(3)] = bad,
                _ => state.sensor_mut(force_id).values[rng.below(3)] = bad,
            }
        }
        if k >= warm_up && !structural && worst_allocating_cycle.is_none() {
            TRACE.with(|t| t.set(true));
        }
        let (_, allocations) = counted(|| sim.step());
        TRACE.with(|t| t.set(false));
        if k >= warm_up {
            if structural {
                excepted += 1;
            } else {
                steady_cycles += 1;
                steady_allocations += allocations;
                if allocations > 0 && worst_allocating_cycle.is_none() {
                    worst_allocating_cycle = Some((k, allocations));
                }
            }
        }
        let c = sim.controller();
        let cmd = c.command();
        tally.add(status_label(cmd.outcome()));
        if cmd.outcome().is_ok() {
            assert!(cmd.x().iter().all(|v| v.is_finite()), "cycle {k}");
            assert_within_rows(c, k);
            let report = cmd.report();
            if !report.blocked_recoveries().is_empty() {
                blocked_cycles += 1;
                held_cycles += usize::from(!report.conflicts().is_empty());
                for name in report.blocked_recoveries().iter().map(|b| &*b.fixture) {
                    assert!(
                        c.contains(name),
                        "cycle {k}: unknown blocked fixture {name}"
                    );
                }
            }
        } else {
            assert_named_safe_stop(c, cmd, k, &mut culprits);
        }
        sim.apply().unwrap();
        if k + 1 == warm_up {
            live_after_warm_up = LIVE.load(Ordering::Relaxed);
        }
        if k >= warm_up && k % 1000 == 0 {
            let live = LIVE.load(Ordering::Relaxed);
            live_min = live_min.min(live);
            live_max = live_max.max(live);
        }
    }
    let elapsed = started.elapsed();
    // Memory flat: back in the warm-up's configuration (every pool fixture in, every fixture active), the
    // live heap is byte for byte what it was after warm-up.
    let c = sim.controller_mut();
    for (i, name) in POOL.iter().enumerate() {
        if !c.contains(name) {
            c.add(*name, pool_fixture(i, &mut rng, &start, &q0))
                .unwrap();
        }
    }
    for n in scenario_names.iter().map(String::as_str).chain(POOL) {
        c.activate(n).unwrap();
    }
    let live_at_end = LIVE.load(Ordering::Relaxed);
    let q = sim.q();
    assert!(q.iter().all(|v| v.is_finite()), "{q:?}");
    println!(
        "soak: {cycles} cycles in {:.2} s ({:.1} us per cycle); {ops} fixture operations, {nans} NaN \
         injections, {spikes} sensor spikes, {jumps} target jumps",
        elapsed.as_secs_f64(),
        elapsed.as_secs_f64() * 1e6 / cycles as f64
    );
    let by_status: Vec<String> = tally.by_label[..tally.used]
        .iter()
        .map(|(l, n)| format!("{l} {n}"))
        .collect();
    println!("soak: cycles by status: {}", by_status.join(", "));
    println!(
        "soak: OK cycles with a blocked recovery: {blocked_cycles}, of which {held_cycles} with the \
         fixtures holding each other named"
    );
    culprits
        .by_status
        .sort_by(|a, b| a.0.cmp(b.0).then(b.2.cmp(&a.2)));
    let named: Vec<String> = culprits
        .by_status
        .iter()
        .map(|(status, i, n)| format!("{status} {} {n}", culprits.names[*i]))
        .collect();
    println!(
        "soak: cycles each fixture was named in, by status: {}",
        named.join(", ")
    );
    println!(
        "soak: live heap bytes after warm-up {live_after_warm_up}, over the run {live_min}..{live_max}, \
         at the end {live_at_end}, peak {}; steady cycles {steady_cycles} with {steady_allocations} allocations, {excepted} \
         cycles that added or replaced a fixture excepted",
        PEAK.load(Ordering::Relaxed)
    );
    if steady_allocations > 0 {
        let first: Option<Backtrace> = FIRST_STEADY.lock().ok().and_then(|mut f| f.take());
        panic!(
            "{steady_allocations} allocations in steady cycles (first: cycle and count \
             {worst_allocating_cycle:?}); the first one's backtrace:\n{}",
            first.map(|b| b.to_string()).unwrap_or_default()
        );
    }
    assert_eq!(
        live_at_end, live_after_warm_up,
        "live heap bytes at the end (warm-up configuration) differ from those after warm-up"
    );
    // And over the run, live bytes stay within a fixed band of the warm-up level (fixtures come and go).
    if live_max >= live_min {
        assert!(
            live_max - live_after_warm_up < 1 << 20,
            "live bytes grew from {live_after_warm_up} to {live_max}"
        );
    }
    // The run exercised what it claims.
    assert!(tally.by_label[..tally.used].iter().any(|e| e.0 == "OK"));
    if cycles >= 10_000 {
        assert!(ops > 0 && nans > 0 && spikes > 0 && jumps > 0);
        assert!(
            tally.by_label[..tally.used]
                .iter()
                .any(|e| e.0 == "FIXTURE_FAILED")
        );
    }
}
