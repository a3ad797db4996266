//! [`Region`]: the one distance query every region and limit fixture answers.

/// A region or limit fixture: how far its point, axis or joints were from its boundary in the last cycle.
///
/// **Convention.** [`clearance`](Self::clearance) is the signed distance to the fixture's boundary, in
/// metres (Cartesian regions, the remote centre) or radians (cone angles, revolute joint ranges; metres for
/// prismatic joints), as of the state of the last cycle the fixture filled its rows in: **positive in the
/// allowed set** (outside a forbidden region, inside an allowed range), zero on the boundary, negative past
/// it. The margin is **not** subtracted (the boundary is the region itself, not the margin band), so a
/// fixture holding its point at the margin reports the margin. For a fixture bounded by several surfaces
/// (polytope faces, box sides, joint ranges) it is the smallest of their signed distances: the Euclidean
/// distance to the boundary wherever the point is allowed, and outside a convex polytope the largest face
/// violation (the Euclidean distance when one face is violated, a lower bound of it past an edge or a
/// corner). `None` before the first cycle, or when the fixture has no such boundary (a Cartesian limit
/// with a motion box only).
///
/// The value is stored while the fixture fills its block (no allocation, no extra geometry): reading it
/// costs nothing and never fails. Each fixture's own geometry helpers (`distance`, `depth`, `angle`, ...)
/// compute the same quantities for any point.
///
/// A fixture that implements `Region` answers [`Fixture::region`](crate::Fixture::region) with
/// `Some(self)`; through it the controller's [`contact`](crate::Controller::contact) query gives the
/// clearance together with the force the fixture's rows exerted in the last cycle.
pub trait Region {
    /// The signed distance to the boundary in the last cycle (see the trait's convention).
    fn clearance(&self) -> Option<f64>;
}
