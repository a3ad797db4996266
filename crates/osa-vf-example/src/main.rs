//! osaVFExample: a simulated 7-joint arm (the Franka Panda) under virtual fixtures.
//!
//! `cargo run --release -p osa-vf-example` plays the shipped scenarios in sequence (teleoperation,
//! cooperative, surgical, conflict, conflict-softened); `-- --scenario NAME|FILE` plays one.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;
use nmr_control_optimizer::BackendKind;
use osa_vf_example::report::{self, Summary};
use osa_vf_example::scenario::{BUILTIN, MAX_CYCLES};
use osa_vf_example::sim::run_scenario_with_progress;
use osa_vf_example::{RunOptions, Scenario};

/// A simulated 7-joint arm under virtual fixtures: runs scenarios, prints a table, writes a CSV log and
/// SVG plots per scenario.
#[derive(Debug, Parser)]
#[command(name = "osa-vf-example", version)]
struct Cli {
    /// A shipped scenario's name (teleoperation, cooperative, surgical, conflict, conflict-softened) or a
    /// scenario file; repeat to play several. Default: all shipped scenarios in sequence.
    #[arg(long, short)]
    scenario: Vec<String>,
    /// Cycles per scenario (default: each scenario's own), at most 1000000.
    #[arg(long, value_parser = clap::value_parser!(u64).range(0..=MAX_CYCLES as u64))]
    cycles: Option<u64>,
    /// Output directory for the CSV logs and SVG plots.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// Print the summaries as JSON on stdout instead of the table.
    #[arg(long)]
    json: bool,
    /// The solver backend: active-set (the native solver, default), clarabel (the interior-point solver),
    /// or auto (the active-set solver up to 200 variables, Clarabel above; the example's 7 joints always
    /// get the active-set solver).
    #[arg(long, value_parser = ["active-set", "clarabel", "auto"])]
    backend: Option<String>,
    /// No progress line on stderr.
    #[arg(long, short)]
    quiet: bool,
}

fn run(cli: &Cli) -> Result<bool, osa_vf_example::Error> {
    let names: Vec<String> = if cli.scenario.is_empty() {
        BUILTIN.iter().map(|s| s.to_string()).collect()
    } else {
        cli.scenario.clone()
    };
    // Parse them all first: a bad file stops the run before anything is simulated.
    let scenarios = names
        .iter()
        .map(|n| Scenario::load(n))
        .collect::<Result<Vec<_>, _>>()?;
    std::fs::create_dir_all(&cli.out).map_err(|source| osa_vf_example::Error::Io {
        path: cli.out.clone(),
        source,
    })?;
    let backend = cli.backend.as_deref().map(|b| match b {
        "clarabel" => BackendKind::Clarabel,
        "auto" => BackendKind::Auto,
        _ => BackendKind::ActiveSet,
    });
    let options = RunOptions {
        cycles: cli.cycles.map(|c| c as usize),
        backend,
    };
    let mut summaries = Vec::new();
    let mut all_ok = true;
    for (i, s) in scenarios.iter().enumerate() {
        let label = format!("[{}/{}] {}", i + 1, scenarios.len(), s.name);
        // indicatif draws only on a terminal: piped or redirected stderr gets no `\r` updates.
        let bar = if cli.quiet {
            ProgressBar::hidden()
        } else {
            ProgressBar::with_draw_target(None, ProgressDrawTarget::stderr())
        };
        bar.set_style(
            ProgressStyle::with_template("{msg}: cycle {pos:>7}/{len} ({percent:>3}%)")
                .expect("a valid template"),
        );
        bar.set_message(label);
        let result = run_scenario_with_progress(s, &options, |k, n| {
            bar.set_length(n as u64);
            bar.set_position(k as u64);
        })?;
        bar.finish();
        let csv = report::write_csv(&result, &cli.out)?;
        let svg = report::write_svg(&result, &cli.out)?;
        if !cli.quiet {
            eprintln!("    wrote {} and {}", csv.display(), svg.display());
        }
        let summary = Summary::of(&result);
        let expected_failure = s.expect.infeasible;
        let ok = if expected_failure {
            summary.failed_cycles == summary.cycles
        } else {
            summary.failed_cycles == 0 && summary.worst_violation <= s.expect.max_violation
        };
        all_ok &= ok;
        summaries.push(summary);
    }
    if cli.json {
        let text = serde_json::to_string_pretty(&summaries).expect("a summary serialises");
        println!("{text}");
    } else {
        print!("{}", report::table(&summaries));
    }
    Ok(all_ok)
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(&cli) {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => {
            eprintln!("some scenario did not behave as its file expects (see the table)");
            ExitCode::from(1)
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}
