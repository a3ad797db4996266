//! Bad scenario files never crash, hang or lie: the shipped scenarios mutated by a seeded PRNG (numbers to
//! extremes, keys dropped, types changed, text cut) go through load, a short run, the report and the plot
//! with the invariants of [`osa_vf_example::fuzzing::check_scenario_bytes`]; the inputs that once failed
//! are kept in `tests/inputs/` and run the same way; the known bad files give their documented errors.

use std::sync::mpsc;
use std::time::Duration;

use osa_vf_example::fuzzing::{Outcome, check_scenario_bytes};
use osa_vf_example::scenario::{BUILTIN, builtin_text};
use osa_vf_example::{Error, RunOptions, Scenario, run_scenario};
use serde_json::Value;

/// Cycles per mutated run: enough for the recovery and the fixtures' rows to act, short enough for
/// hundreds of inputs in seconds.
const CYCLES: usize = 20;
/// A run that takes longer than this counts as a hang.
const HANG: Duration = Duration::from_secs(60);

/// Runs the check on another thread, failing on a broken invariant, a panic or a hang.
fn check(label: &str, data: Vec<u8>) -> Outcome {
    let (tx, rx) = mpsc::channel();
    let shown = String::from_utf8_lossy(&data[..data.len().min(4000)]).into_owned();
    std::thread::spawn(move || {
        let _ = tx.send(check_scenario_bytes(&data, CYCLES));
    });
    match rx.recv_timeout(HANG) {
        Ok(Ok(outcome)) => outcome,
        Ok(Err(violation)) => panic!("{label}: {violation}\ninput:\n{shown}"),
        Err(mpsc::RecvTimeoutError::Disconnected) => panic!("{label}: panicked\ninput:\n{shown}"),
        Err(mpsc::RecvTimeoutError::Timeout) => panic!("{label}: hung\ninput:\n{shown}"),
    }
}

/// The values a number is replaced by.
const EXTREMES: [&str; 16] = [
    "0",
    "-0.0",
    "-1",
    "1e308",
    "-1e308",
    "1e-310",
    "5e-324",
    "1e15",
    "18446744073709551615",
    "9007199254740993",
    "1e9",
    "3",
    "0.5",
    "1e400",
    "\"NaN\"",
    "\"inf\"",
];

/// Every node of a JSON value, by its path of keys and indices.
fn paths(v: &Value, prefix: &mut Vec<PathStep>, out: &mut Vec<Vec<PathStep>>) {
    out.push(prefix.clone());
    match v {
        Value::Object(m) => {
            for (k, c) in m {
                prefix.push(PathStep::Key(k.clone()));
                paths(c, prefix, out);
                prefix.pop();
            }
        }
        Value::Array(a) => {
            for (i, c) in a.iter().enumerate() {
                prefix.push(PathStep::Index(i));
                paths(c, prefix, out);
                prefix.pop();
            }
        }
        _ => {}
    }
}

#[derive(Clone, Debug)]
enum PathStep {
    Key(String),
    Index(usize),
}

fn node<'a>(v: &'a mut Value, path: &[PathStep]) -> &'a mut Value {
    path.iter().fold(v, |v, s| match s {
        PathStep::Key(k) => &mut v[k.as_str()],
        PathStep::Index(i) => &mut v[*i],
    })
}

/// One mutation at a random node: a number to an extreme, a node to another type, a key dropped, an
/// array emptied or grown, a string to a path or an empty one.
fn mutate(v: &mut Value, rng: &mut fastrand::Rng) {
    let mut all = Vec::new();
    paths(v, &mut Vec::new(), &mut all);
    // Half the time a fixture's own parameter (constraints[i].key): they are few among the nodes of a
    // file, and they are what sizes the tableau and feeds the library.
    let params: Vec<&Vec<PathStep>> = all
        .iter()
        .filter(|p| p.len() == 3 && matches!(&p[0], PathStep::Key(k) if k == "constraints"))
        .collect();
    let path = if !params.is_empty() && rng.bool() {
        params[rng.usize(..params.len())]
    } else {
        &all[rng.usize(..all.len())]
    };
    let n = node(v, path);
    match rng.u8(..8) {
        0..=2 if n.is_number() || n.is_array() => {
            let target = if let Value::Array(a) = n {
                if a.is_empty() {
                    return;
                }
                let i = rng.usize(..a.len());
                &mut a[i]
            } else {
                n
            };
            let text = EXTREMES[rng.usize(..EXTREMES.len())];
            // 1e400 is no double: serde_json refuses it, which is a case to test too; keep it as text.
            *target = serde_json::from_str(text).unwrap_or(Value::String(text.into()));
        }
        3 => {
            if let Some((PathStep::Key(k), parent)) = path.split_last()
                && let Value::Object(m) = node(v, parent)
            {
                m.remove(k);
            }
        }
        4 => {
            *n = match rng.u8(..6) {
                0 => Value::Null,
                1 => Value::Bool(true),
                2 => Value::String("abc".into()),
                3 => Value::Array(vec![]),
                4 => serde_json::json!({}),
                _ => serde_json::json!([1, 2, 3]),
            };
        }
        5 => {
            if let Value::Array(a) = n {
                if rng.bool() {
                    a.clear();
                } else if let Some(first) = a.first().cloned() {
                    a.extend(std::iter::repeat_n(first, rng.usize(1..40)));
                }
            }
        }
        6 => {
            if n.is_string() {
                let s = ["../up", "/abs", "", ".hidden", "a b", "ü", "x/y", "CON"];
                *n = Value::String(s[rng.usize(..s.len())].into());
            }
        }
        _ => {
            if let Value::Object(m) = n {
                m.insert("unexpected".into(), Value::from(1));
            }
        }
    }
}

/// Mutated shipped scenarios: no panic, no hang, clear errors, safe cycles.
#[test]
fn mutated_shipped_scenarios_never_crash_hang_or_lie() {
    let mut rng = fastrand::Rng::with_seed(0x5eed_0016);
    let (mut refused, mut ran, mut failed_safe) = (0, 0, 0);
    for name in BUILTIN {
        let base: Value = serde_json::from_str(builtin_text(name).unwrap()).unwrap();
        for case in 0..400 {
            let mut v = base.clone();
            for _ in 0..rng.usize(1..4) {
                mutate(&mut v, &mut rng);
            }
            let mut text = serde_json::to_string_pretty(&v).unwrap();
            // Now and then the text itself: cut short, or given a byte-order mark.
            match rng.u8(..10) {
                0 => text.truncate(rng.usize(..text.len())),
                1 => text.insert(0, '\u{feff}'),
                _ => {}
            }
            match check(&format!("{name} #{case}"), text.into_bytes()) {
                Outcome::Refused(_) | Outcome::NotText => refused += 1,
                Outcome::Ran { failed, .. } => {
                    ran += 1;
                    failed_safe += usize::from(failed > 0);
                }
            }
        }
    }
    // The mutations reach both sides: files refused and files that ran (some failing safe).
    assert!(refused > 50 && ran > 50, "refused {refused}, ran {ran}");
    assert!(
        failed_safe > 0,
        "no run failed safe: the mutations are too mild"
    );
}

/// The inputs that once broke an invariant (`tests/inputs/*.json`), each now refused or run safely.
#[test]
fn inputs_that_once_failed_now_pass() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/inputs");
    let mut n = 0;
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        check(&path.display().to_string(), std::fs::read(&path).unwrap());
        n += 1;
    }
    assert!(n >= 6, "{n} inputs in {dir}");
}

fn input(name: &str) -> String {
    let path = format!("{}/tests/inputs/{name}", env!("CARGO_MANIFEST_DIR"));
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

fn refusal(text: &str) -> (Option<String>, Option<String>, String) {
    match Scenario::from_json(text, "file") {
        Err(Error::Scenario {
            fixture,
            field,
            message,
            ..
        }) => (fixture, field, message),
        other => panic!("expected a scenario error, got {other:?}"),
    }
}

/// s01: a name is a file name, never a path; an empty name is refused too.
#[test]
fn a_name_is_a_file_name() {
    let text = input("s01_name_traversal.json");
    let (_, field, m) = refusal(&text);
    assert_eq!(field.as_deref(), Some("name"), "{m}");
    for bad in ["/tmp/abs", "", ".hidden", "a/b", "a\\\\b", ".."] {
        let t = text.replace("\"../escaped-by-name\"", &format!("{bad:?}"));
        let (_, field, m) = refusal(&t);
        assert_eq!(field.as_deref(), Some("name"), "{bad}: {m}");
    }
    let t = text.replace("\"../escaped-by-name\"", "\"tele_op-2.v1\"");
    assert_eq!(
        Scenario::from_json(&t, "file").unwrap().name,
        "tele_op-2.v1"
    );
}

/// s02: cycles beyond the documented limit are refused, in the file and as a run option.
#[test]
fn cycles_are_bounded() {
    let (_, field, m) = refusal(&input("s02_cycles_1e15.json"));
    assert_eq!(field.as_deref(), Some("cycles"), "{m}");
    let s = Scenario::load("conflict").unwrap();
    let options = RunOptions {
        cycles: Some(usize::MAX),
        backend: None,
    };
    match run_scenario(&s, &options) {
        Err(Error::InvalidOption { option, .. }) => assert_eq!(option, "cycles"),
        other => panic!("expected an option error, got {other:?}"),
    }
}

/// s03, s04: a polygon of 1e9 or usize::MAX sides is refused naming the fixture and the field.
#[test]
fn huge_polygons_are_refused_by_name() {
    for file in [
        "s03_cylinder_sides_1e9.json",
        "s04_cylinder_sides_usize_max.json",
    ] {
        let (fixture, field, m) = refusal(&input(file));
        assert_eq!(fixture.as_deref(), Some("tube"), "{file}: {m}");
        assert_eq!(field.as_deref(), Some("sides"), "{file}: {m}");
    }
}

/// s05 and an empty run: every cycle fails safe naming the fixture, and the run ends with its report and
/// plot (writing the plot used to hang).
#[test]
fn an_unplottable_run_still_ends_with_its_report() {
    let s = Scenario::from_json(&input("s05_tool_offset_1e308.json"), "s05").unwrap();
    let r = run_scenario(
        &s,
        &RunOptions {
            cycles: Some(50),
            backend: None,
        },
    )
    .unwrap();
    assert_eq!(r.failed_cycles, 50);
    // The first fixture in file order that reads the tool: the follow (every fixture declares its reads).
    assert!(
        r.named_fixtures.iter().any(|n| n == "operator"),
        "{:?}",
        r.named_fixtures
    );
    assert_eq!(r.final_q, s.initial_q, "a safe stop does not move the arm");
    let svg = osa_vf_example::plot::draw_to_string(&r).unwrap();
    assert!(
        svg.contains("no finite position"),
        "the plot says why it is empty; tool at {:?}",
        r.records[0].tool
    );
    let empty = run_scenario(
        &Scenario::load("conflict").unwrap(),
        &RunOptions {
            cycles: Some(0),
            backend: None,
        },
    )
    .unwrap();
    let svg = osa_vf_example::plot::draw_to_string(&empty).unwrap();
    assert!(svg.contains("no cycle was run"));
}

/// s06: a start 1e308 rad past the joint limits is refused at set-up, naming the joint.
#[test]
fn an_absurd_start_is_refused_naming_the_joint() {
    let s = Scenario::from_json(&input("s06_initial_q_1e308.json"), "s06").unwrap();
    match run_scenario(&s, &RunOptions::default()) {
        Err(Error::Scenario { field, message, .. }) => {
            assert_eq!(field.as_deref(), Some("initial_q[0]"));
            assert!(
                message.contains("panda_joint1") && message.contains("1e308"),
                "{message}"
            );
        }
        other => panic!("expected a scenario error, got {other:?}"),
    }
}

/// Found by the mutations: a 7-joint problem that stops at the solver's iteration limit (an admittance
/// `gain_along` of 9e15 (m/s)/N). The command is zero (checked by `inputs_that_once_failed_now_pass`), and
/// every failed cycle names the fixture whose rows' scale stands out: the compliance.
#[test]
fn a_badly_scaled_admittance_is_solved_or_names_its_fixture() {
    let s = Scenario::from_json(&input("m01_cooperative_gain_along_9e15.json"), "m01").unwrap();
    let r = run_scenario(
        &s,
        &RunOptions {
            cycles: Some(20),
            backend: None,
        },
    )
    .unwrap();
    assert!(
        r.failed_cycles == 0 || r.named_fixtures == ["compliance"],
        "{:?} {:?}",
        r.named_fixtures,
        r.failures.first()
    );
}

/// Found by the mutations: a target waypoint 1.8e19 m away drove the solver to its iteration limit; it is
/// refused at load, naming the field.
#[test]
fn a_waypoint_out_of_reach_is_refused() {
    let (_, field, m) = refusal(&input("m02_teleoperation_waypoint_1e19.json"));
    assert_eq!(field.as_deref(), Some("target.waypoints"), "{m}");
}

/// Found by the mutations: a period of 1e-310 s (its inverse is no number) failed every cycle with no
/// fixture to name; it is refused at load.
#[test]
fn a_period_without_an_inverse_is_refused() {
    let (_, field, m) = refusal(&input("m03_conflict_dt_1e-310.json"));
    assert_eq!(field.as_deref(), Some("dt"), "{m}");
}

/// Found by the `scenario_file` target: an unknown field whose own name holds a run of 40 digits
/// (`cons888...888traints`) was refused with a message that echoes the key, and the message check took
/// the key's digits for "a number printed in full". Digits the file itself holds are the user's text; a
/// long number the file does not hold (1e308 printed in 309 digits) is still caught.
#[test]
fn digits_echoed_from_the_file_are_not_a_number_printed_in_full() {
    use osa_vf_example::fuzzing::{check_message, check_message_about};

    let text = input("f01_digits_in_unknown_field.json");
    let message = Scenario::from_json(&text, "f01").unwrap_err().to_string();
    let digits = "8".repeat(40);
    assert!(message.contains(&digits), "{message}");
    check_message_about(&message, &text).unwrap();
    assert!(matches!(
        check_scenario_bytes(text.as_bytes(), CYCLES),
        Ok(Outcome::Refused(_))
    ));
    // The same message about a file that does not hold those digits, and a bound printed in full.
    assert!(check_message(&message).is_err());
    let printed = format!("bound {:.0} is too large", 1e308);
    assert!(check_message_about(&printed, &text.replace("0.49", "1e308")).is_err());
}

/// Found by the `scenario_file` target's long run: an unknown key that holds "line " (`...itline holds
/// still...`), echoed by serde next to its position, was taken for a position given twice (f02-f04); a
/// fixture named with a run of 36 digits, echoed in the report's table, for a number printed in full
/// (f05). The user's own text is left out of the message checks; the program's own wording still is
/// checked.
#[test]
fn the_files_own_text_echoed_back_is_not_held_against_the_message() {
    use osa_vf_example::fuzzing::check_message_about;

    for file in [
        "f02_line_in_unknown_field.json",
        "f03_line_in_unknown_field.json",
        "f04_line_in_unknown_field.json",
        "f05_digits_in_fixture_name.json",
    ] {
        let text = input(file);
        check(file, text.clone().into_bytes());
        if let Err(e) = Scenario::from_json(&text, "f") {
            check_message_about(&e.to_string(), &text).unwrap();
        }
    }
    let text = input("f02_line_in_unknown_field.json");
    let twice = "unknown field at line 2 column 3 (line 2, column 3)";
    assert!(check_message_about(twice, &text).is_err());
}
