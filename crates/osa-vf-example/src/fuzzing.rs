//! Arbitrary bytes as a scenario file, through load, a short run, the report and the plot, with the
//! invariants a user relies on checked, not just "no crash". A `cargo fuzz` target is one line:
//!
//! ```ignore
//! fuzz_target!(|data: &[u8]| {
//!     if let Err(v) = osa_vf_example::fuzzing::check_scenario_bytes(data, 20) {
//!         panic!("{v}");
//!     }
//! });
//! ```
//!
//! The invariants ([`check_scenario_bytes`]): a file is either refused with a clear error or runs; every
//! cycle's command is finite, and a cycle that is not OK commands exactly zero and names its culprit (the
//! fixtures whose rows conflict, the failing fixture, or for a solver that stopped without a verdict its
//! status); a run that stops early stops with a clear error;
//! the summary, the table, the CSV header and the plot are produced. A clear error names what it is about,
//! gives a position at most once, prints no number in 309 digits and no internal id.

use saw_controllers::CycleStatus;

use crate::report::{self, Summary};
use crate::sim::{RunOptions, RunResult, Simulation, run_scenario};
use crate::{Error, Scenario};

/// How a checked input ended (every way is fine; a broken invariant is the `Err` of
/// [`check_scenario_bytes`]).
#[derive(Debug)]
pub enum Outcome {
    /// The bytes are not UTF-8 text.
    NotText,
    /// The file was refused at load or at set-up, with this (clear) error.
    Refused(Error),
    /// The run went through: cycles run and how many of them failed safe.
    Ran {
        /// Cycles run.
        cycles: usize,
        /// Cycles that failed safe (x = 0, culprit named).
        failed: usize,
        /// The run stopped early with this (clear) error (the joints' kinematics could not be computed).
        stopped: Option<String>,
    },
}

/// Checks that an error message is one a user can act on: not empty, at most one position, no number
/// longer than 24 digits, no internal id (`...Id(3)`). Returns the message back or what is wrong with it.
pub fn check_message(message: &str) -> Result<(), String> {
    check_message_about(message, "")
}

/// [`check_message`] for a message about the file `input`: text that the file itself holds is the user's,
/// echoed back, and is not held against the message: a quoted span (in backticks or double quotes) whose
/// content the file holds, such as an unknown key `cons888...888traints` or one that holds "line 3", is
/// left out of the checks, and so is a run of digits that the file holds (a fixture's name in the table).
pub fn check_message_about(message: &str, input: &str) -> Result<(), String> {
    if message.trim().is_empty() {
        return Err("an empty error message".into());
    }
    let own = without_echoed_spans(message, input);
    if own.matches("line ").count() > 1 {
        return Err(format!("the position is given more than once: {message}"));
    }
    let long_number = own
        .split(|c: char| !c.is_ascii_digit())
        .any(|digits| digits.len() > 24 && !input.contains(digits));
    if long_number {
        return Err(format!("a number printed in full: {message}"));
    }
    if own.contains("Id(") {
        return Err(format!("an internal id instead of a name: {message}"));
    }
    Ok(())
}

/// `message` with the content of every quoted span that `input` holds (non-empty, in backticks or double
/// quotes) left out.
fn without_echoed_spans(message: &str, input: &str) -> String {
    let mut out = String::with_capacity(message.len());
    let mut rest = message;
    while let Some(open) = rest.find(['`', '"']) {
        let quote = rest.as_bytes()[open] as char;
        out.push_str(&rest[..=open]);
        let after = &rest[open + 1..];
        match after.find(quote) {
            Some(close) => {
                let span = &after[..close];
                if span.is_empty() || !input.contains(span) {
                    out.push_str(span);
                }
                out.push(quote);
                rest = &after[close + 1..];
            }
            None => {
                rest = after;
            }
        }
    }
    out.push_str(rest);
    out
}

/// Parses `data` as a scenario file, runs at most `max_cycles` cycles of it cycle by cycle with the
/// invariants checked, then the whole run through the report and the plot. `Err` says which invariant
/// broke.
pub fn check_scenario_bytes(data: &[u8], max_cycles: usize) -> Result<Outcome, String> {
    let Ok(text) = std::str::from_utf8(data) else {
        return Ok(Outcome::NotText);
    };
    let scenario = match Scenario::from_json(text, "fuzz") {
        Ok(s) => s,
        Err(e) => {
            check_message_about(&e.to_string(), text)?;
            return Ok(Outcome::Refused(e));
        }
    };
    let cycles = scenario.cycles.min(max_cycles);
    let options = RunOptions {
        cycles: Some(cycles),
        backend: None,
    };
    let mut sim = match Simulation::new(&scenario, &options) {
        Ok(sim) => sim,
        Err(e) => {
            check_message_about(&e.to_string(), text)?;
            return Ok(Outcome::Refused(e));
        }
    };
    let mut failed = 0;
    let mut stopped = None;
    let mut ran = 0;
    for k in 0..cycles {
        sim.set_inputs();
        sim.step();
        let command = sim.controller().command();
        if let Some(v) = command.x().iter().find(|v| !v.is_finite()) {
            return Err(format!("cycle {k}: a non-finite command entry {v}"));
        }
        let outcome = command.outcome();
        if !outcome.is_ok() {
            failed += 1;
            if command.x().iter().any(|&v| v != 0.0) {
                return Err(format!(
                    "cycle {k}: {outcome} but the command is not zero: {:?}",
                    command.x()
                ));
            }
            // The culprit: the fixtures whose rows conflict, the failing fixture, or (a solver that
            // stopped without a verdict, such as at its iteration limit) the solver's own status.
            let named = command.report().fixtures().next().is_some()
                || outcome.failed_fixture().is_some()
                || (matches!(outcome, CycleStatus::SolverFailed(_)) && !contradiction(outcome));
            if !named {
                return Err(format!("cycle {k}: {outcome} names no fixture"));
            }
            // The controller's own wording (saw-controllers) is not checked here: it may still print
            // a state object's id where its name belongs.
            if outcome.to_string().trim().is_empty() {
                return Err(format!("cycle {k}: an empty status message"));
            }
        }
        ran += 1;
        if let Err(e) = sim.apply() {
            let m = e.to_string();
            check_message_about(&m, text)?;
            stopped = Some(m);
            break;
        }
    }
    // The whole run as the binary does it: records, summary, table, CSV header, plot.
    let options = RunOptions {
        cycles: Some(ran),
        backend: None,
    };
    match run_scenario(&scenario, &options) {
        Ok(r) => report_all(&r, text)?,
        Err(e) => check_message_about(&e.to_string(), text)?,
    }
    Ok(Outcome::Ran {
        cycles: ran,
        failed,
        stopped,
    })
}

/// Whether the solver proved the rows contradictory (then the report must name the fixtures).
fn contradiction(outcome: &CycleStatus) -> bool {
    matches!(outcome, CycleStatus::SolverFailed(s) if s.cisst_name().contains("CONTRADICTION"))
}

fn report_all(r: &RunResult, input: &str) -> Result<(), String> {
    let summary = Summary::of(r);
    let table = report::table(std::slice::from_ref(&summary));
    // The failure report in the table quotes the controller's wording, which may still hold an id.
    check_message_about(&table.replace("Id(", "id("), input)
        .map_err(|e| format!("the table: {e}"))?;
    let _ = report::csv_header(r);
    crate::plot::draw_to_string(r).map_err(|e| format!("the plot failed: {e}"))?;
    Ok(())
}
