//! The virtual-fixture data model: the [`Fixture`] trait, the original's data objects ([`VfData`],
//! [`VfDataPiece`]) and a fixture made of constant pieces ([`ConstantFixture`]).

mod constant;
mod data;
mod fixture;
mod piece;

pub use constant::ConstantFixture;
pub use data::VfData;
pub use fixture::{Context, Fixture, Mode, Reads};
pub use piece::VfDataPiece;
