//! The [`Fixture`] trait: what every virtual fixture implements (the original's `osaVFData::UpdateData`),
//! and the [`Context`] of one cycle.

use nmr_control_optimizer::{Block, BlockSize};

use crate::fixtures::kit::BoundaryMotion;
use crate::{Error, JointStateId, KinematicsId, Region, SensorId, State};

/// What x means: the units of the command.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Mode {
    /// x is a joint position increment for this cycle (rad or m per cycle); upstream's JPOS.
    #[default]
    JointIncrement,
    /// x is a joint velocity (rad/s or m/s), held for dt; upstream's JVEL.
    JointVelocity,
}

/// What a fixture sees during one cycle's filling pass.
///
/// Built with [`Context::new`]; the controller's context has no boundary motion, the
/// [`Attached`](crate::fixtures::kit::Attached) wrapper's context has its frame's
/// ([`with_boundary_motion`](Self::with_boundary_motion)).
#[derive(Debug, Clone, Copy)]
pub struct Context<'a> {
    /// The state, already updated for this cycle (offsets recomputed).
    pub state: &'a State,
    /// What x means.
    pub mode: Mode,
    /// The cycle's period in seconds (> 0).
    pub dt: f64,
    /// How far the fixture's boundary moves relative to its points over the cycle (zero unless wrapped).
    boundary_motion: BoundaryMotion,
}

impl<'a> Context<'a> {
    /// The context of a cycle of period `dt` on `state` in `mode`, its boundary fixed.
    pub const fn new(state: &'a State, mode: Mode, dt: f64) -> Self {
        Context {
            state,
            mode,
            dt,
            boundary_motion: BoundaryMotion::NONE,
        }
    }

    /// This context with the boundary moving by `motion` over the cycle (what the
    /// [`Attached`](crate::fixtures::kit::Attached) wrapper hands its inner fixture).
    pub const fn with_boundary_motion(mut self, motion: BoundaryMotion) -> Self {
        self.boundary_motion = motion;
        self
    }

    /// How far the fixture's boundary moves relative to its points over this cycle, for the damper rows
    /// ([`DamperRows::with_boundary_advance`](crate::fixtures::kit::DamperRows::with_boundary_advance)):
    /// zero for a fixture that is not wrapped.
    pub const fn boundary_motion(&self) -> BoundaryMotion {
        self.boundary_motion
    }
}

impl Context<'_> {
    /// The factor that turns x into this cycle's joint increment: dq = increment_scale() * x, i.e. 1 in
    /// [`Mode::JointIncrement`] and dt in [`Mode::JointVelocity`]. This is the one place dt enters the rows:
    /// a fixture states its rows in terms of dq (geometry) and multiplies its x coefficients by this.
    pub fn increment_scale(&self) -> f64 {
        match self.mode {
            Mode::JointIncrement => 1.0,
            Mode::JointVelocity => self.dt,
        }
    }
}

/// A virtual fixture: it sizes its block from the state, then fills it every cycle.
///
/// A fixture keeps its parameters and the ids its names resolved to; everything else arrives in the
/// arguments. `size` and `update_data` run every cycle and must not allocate.
pub trait Fixture: Send {
    /// Resolves the fixture's kinematics and sensor names against the state, once (and again whenever the
    /// fixture is added to a controller). The error names what is missing.
    fn initialize(&mut self, state: &State) -> Result<(), Error>;

    /// The rows and slacks this fixture needs this cycle (upstream's ComputeConstraintSize + ReserveSpace).
    fn size(&self, state: &State) -> BlockSize;

    /// The largest block this fixture can ask for in any cycle from now on (each of its four sizes at
    /// least what [`size`](Self::size) may return for any state), read at set-up time: the controller
    /// reserves the sum over its fixtures when one is added or replaced, so that a cycle whose sizes are
    /// new (the tool entered a margin band and a recovery slack appears, a mesh's rows within reach grow)
    /// still allocates nothing. A bound too low costs an allocation in the cycle that exceeds it, nothing
    /// else.
    ///
    /// The default: [`size`](Self::size) in this state, with one more slack when that slack would be the
    /// fixture's [`recovery_slack`](Self::recovery_slack) (the kit's recovery rule adds its σ only in the
    /// cycles the fixture is inside). A fixture whose rows depend on the state says its own bound.
    fn max_size(&self, state: &State) -> BlockSize {
        let size = self.size(state);
        if self.recovery_slack(size).is_some() {
            return size;
        }
        let with_recovery = size.with_slacks(size.slacks.saturating_add(1));
        match self.recovery_slack(with_recovery) {
            Some(j) if j == size.slacks => with_recovery,
            _ => size,
        }
    }

    /// Fills the fixture's block (every entry is zero on entry). Upstream's UpdateData / FillInTableauRefs.
    fn update_data(&mut self, ctx: &Context<'_>, block: &mut Block<'_>) -> Result<(), Error>;

    /// The state objects the fixture reads (resolved by [`initialize`](Self::initialize)): every kinematics
    /// whose frame, twist or Jacobian enters its rows (a reference frame too), every joint state it reads or
    /// moves, every sensor it reads. The controller checks them for NaN and infinities before the fixture
    /// fills its block, and fails the cycle naming the fixture and the object if one holds a non-finite
    /// value. There is no default: a fixture states what it reads ([`Reads::NOTHING`] for one that reads
    /// no state, such as a constant tableau), so that the check cannot be forgotten. Before `initialize`
    /// has resolved the ids, a fixture returns what it has (typically nothing). The rows the fixture writes
    /// are checked in any case.
    fn reads(&self) -> Reads<'_>;

    /// Which slack of the block the fixture asked for (`size`, as returned by [`size`](Self::size) this
    /// cycle) is its recovery slack: the σ in [0, 1] of the kit's recovery rule
    /// ([`DamperRows`](crate::fixtures::kit::DamperRows)), numbered within the block; `None` when the block
    /// has none. The controller reads it after a solve to report a blocked recovery (σ at its limit: the
    /// fixture wants out of its margin band and the other hard rows do not let it). The default: none.
    fn recovery_slack(&self, size: BlockSize) -> Option<usize> {
        let _ = size;
        None
    }

    /// The fixture as a [`Region`] (its clearance), for a region or limit fixture; `None` (the default)
    /// for the others. A region fixture answers `Some(self)`. Through it the controller's
    /// [`contact`](crate::Controller::contact) query gives every region fixture's clearance together with
    /// the force its rows exerted in the last cycle.
    fn region(&self) -> Option<&dyn Region> {
        None
    }
}

/// The state objects a fixture reads, as ids into the [`State`] (see [`Fixture::reads`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Reads<'a> {
    /// Kinematics read (their frame, twist and Jacobian are checked, and the joint state their Jacobian's
    /// columns belong to).
    pub kinematics: &'a [KinematicsId],
    /// Joint states read directly.
    pub joint_states: &'a [JointStateId],
    /// Sensors read.
    pub sensors: &'a [SensorId],
}

impl Reads<'_> {
    /// Reads nothing.
    pub const NOTHING: Reads<'static> = Reads {
        kinematics: &[],
        joint_states: &[],
        sensors: &[],
    };
}

/// A boxed fixture is a fixture (so fixtures built at run time, e.g. from a scenario file, can be added).
impl<F: Fixture + ?Sized> Fixture for Box<F> {
    fn initialize(&mut self, state: &State) -> Result<(), Error> {
        (**self).initialize(state)
    }

    fn size(&self, state: &State) -> BlockSize {
        (**self).size(state)
    }

    fn update_data(&mut self, ctx: &Context<'_>, block: &mut Block<'_>) -> Result<(), Error> {
        (**self).update_data(ctx, block)
    }

    fn reads(&self) -> Reads<'_> {
        (**self).reads()
    }

    fn recovery_slack(&self, size: BlockSize) -> Option<usize> {
        (**self).recovery_slack(size)
    }

    fn region(&self) -> Option<&dyn Region> {
        (**self).region()
    }

    fn max_size(&self, state: &State) -> BlockSize {
        (**self).max_size(state)
    }
}
