//! The virtual-fixture data model: the [`Fixture`] trait, the original's data objects ([`VfData`],
//! [`VfDataPiece`]), a fixture made of constant pieces ([`ConstantFixture`]) and the distance query of
//! region and limit fixtures ([`Region`]).

mod constant;
mod data;
mod fixture;
mod piece;
mod region;

pub use constant::ConstantFixture;
pub use data::VfData;
pub use fixture::{Context, Fixture, Mode, Reads};
pub use piece::VfDataPiece;
pub use region::Region;
