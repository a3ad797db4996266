//! The actuated joints: the model's columns, with their limits from the URDF.

/// How an actuated joint moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    /// A rotation about the axis within position limits, in radians.
    Revolute,
    /// A rotation about the axis without position limits (its limits are infinite), in radians.
    Continuous,
    /// A translation along the axis, in metres.
    Prismatic,
}

/// An actuated joint (a revolute, continuous or prismatic joint that mimics no other): one entry of the
/// model's joint vector and one column of its Jacobians. Limits as in the URDF's `<limit>` (a continuous
/// joint's position limits are infinite; a missing `<limit>` reads as zeros, as urdf-rs reads it).
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    /// The URDF joint name (in a [`World`](crate::World), prefixed with the robot's name and `/`).
    pub name: String,
    /// Revolute, continuous or prismatic.
    pub kind: JointKind,
    /// Lower position limit (rad or m).
    pub lower: f64,
    /// Upper position limit (rad or m).
    pub upper: f64,
    /// Velocity limit (absolute value), per second.
    pub velocity: f64,
    /// Effort limit (absolute value), N m or N.
    pub effort: f64,
}

/// A joint that follows an actuated one: q = multiplier q_master + offset (URDF's `<mimic>`). Its motion is
/// folded into the master's Jacobian column, scaled by the multiplier.
#[derive(Debug, Clone, PartialEq)]
pub struct MimicJoint {
    /// The URDF joint name.
    pub name: String,
    /// The actuated joint it follows (its index in the joint vector). A mimic of a mimic is resolved to the
    /// actuated joint at the end of the chain, the multipliers and offsets composed.
    pub master: usize,
    /// q = multiplier q_master + offset.
    pub multiplier: f64,
    /// q = multiplier q_master + offset (rad or m).
    pub offset: f64,
}
