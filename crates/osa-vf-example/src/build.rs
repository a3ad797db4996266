//! Scenario constraints -> fixtures (being written).
use crate::{Error, Robot, Scenario};
use saw_controllers::Controller;
/// Adds the scenario's fixtures to the controller, in file order.
pub fn add_fixtures(_c: &mut Controller, _s: &Scenario, _r: &Robot) -> Result<(), Error> {
    Ok(())
}
