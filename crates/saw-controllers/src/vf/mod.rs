//! The virtual-fixture data model: the [`Fixture`] trait and the original's data objects.

mod fixture;

pub use fixture::{Context, Fixture, Mode};
