//! What a user sees after a run: the summary table, the CSV log of every cycle, the SVG plots and the JSON
//! summary.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::Error;
use crate::scenario::check_name;
use crate::sim::{CycleRecord, RunResult};

/// The numbers of one run.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// Scenario name.
    pub name: String,
    /// Cycles run.
    pub cycles: usize,
    /// Cycles that failed safe (no motion).
    pub failed_cycles: usize,
    /// RMS tracking error (m) over the judged cycles (target admissible for the settle time).
    pub tracking_rms: Option<f64>,
    /// Largest tracking error (m) over the judged cycles.
    pub tracking_max: Option<f64>,
    /// Tracking error at the last cycle (m).
    pub tracking_final: Option<f64>,
    /// Judged cycles.
    pub judged_cycles: usize,
    /// Worst boundary violation (positive: crossed by that much; 0: never crossed).
    pub worst_violation: f64,
    /// The boundary of the worst violation.
    pub worst_boundary: Option<String>,
    /// Each boundary's smallest distance over the run.
    pub min_distances: Vec<Closest>,
    /// The largest force each region fixture among the boundaries exerted over the run.
    pub peak_forces: Vec<PeakForce>,
    /// Time per cycle in Controller::step (us): median.
    pub step_us_p50: f64,
    /// 99th percentile.
    pub step_us_p99: f64,
    /// Maximum.
    pub step_us_max: f64,
    /// Time per cycle in the fill part of the step (us, `Command::fill_time`): median.
    pub fill_us_p50: f64,
    /// 99th percentile.
    pub fill_us_p99: f64,
    /// Maximum.
    pub fill_us_max: f64,
    /// Time per cycle in the solve (us, `Command::solve_time`; 0 for a cycle that failed before it): median.
    pub solve_us_p50: f64,
    /// 99th percentile.
    pub solve_us_p99: f64,
    /// Maximum.
    pub solve_us_max: f64,
    /// Mean solver iterations per cycle.
    pub iterations_mean: f64,
    /// Most solver iterations in a cycle.
    pub iterations_max: usize,
    /// Statuses seen and how often.
    pub statuses: Vec<(String, usize)>,
    /// The first failure: cycle, why, the fixtures named, the command.
    pub first_failure: Option<String>,
    /// OK cycles in which a fixture's recovery was blocked (the tool held still inside its margin band).
    pub blocked_cycles: usize,
    /// The blocked recoveries: which fixtures, in how many cycles, and which fixtures hold them.
    pub blocked_recoveries: Option<String>,
}

/// A boundary's closest approach over a run.
#[derive(Debug, Clone, Serialize)]
pub struct Closest {
    /// The boundary (its fixture's name).
    pub boundary: String,
    /// The smallest signed distance (negative: crossed), in `unit`.
    pub distance: f64,
    /// "m", "rad" or "rad/s".
    pub unit: &'static str,
}

/// The largest force a boundary's region fixture exerted over a run ([`Boundary::fixture_force`]).
///
/// [`Boundary::fixture_force`]: crate::boundary::Boundary::fixture_force
#[derive(Debug, Clone, Serialize)]
pub struct PeakForce {
    /// The boundary (its fixture's name).
    pub boundary: String,
    /// The largest force, in `unit` (0: the fixture never pressed).
    pub force: f64,
    /// "obj/m" (objective units per metre of the tool point's motion) or "obj/rad" (per radian, joint
    /// limits).
    pub unit: &'static str,
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    let i = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted[i]
}

impl Summary {
    /// Computes the summary of a run.
    pub fn of(r: &RunResult) -> Summary {
        let sorted = |f: fn(&CycleRecord) -> f64| {
            let mut v: Vec<f64> = r.records.iter().map(f).collect();
            v.sort_by(f64::total_cmp);
            v
        };
        let times = sorted(|c| c.step_us);
        let fill = sorted(|c| c.fill_us);
        let solve = sorted(|c| c.solve_us);
        let judged: Vec<f64> = r
            .records
            .iter()
            .filter(|c| c.judged)
            .map(|c| c.tracking_error)
            .collect();
        let has_goal = r.records.first().is_some_and(|c| c.target.is_some());
        let mut statuses: Vec<(String, usize)> = Vec::new();
        for c in &r.records {
            match statuses.iter_mut().find(|(s, _)| s == c.status) {
                Some(e) => e.1 += 1,
                None => statuses.push((c.status.to_string(), 1)),
            }
        }
        let (worst, wb) = r.worst_violation();
        let n = r.records.len().max(1) as f64;
        Summary {
            name: r.name.clone(),
            cycles: r.records.len(),
            failed_cycles: r.failed_cycles,
            tracking_rms: (!judged.is_empty())
                .then(|| (judged.iter().map(|e| e * e).sum::<f64>() / judged.len() as f64).sqrt()),
            tracking_max: judged.iter().copied().reduce(f64::max),
            tracking_final: has_goal
                .then(|| r.records.last().map(|c| c.tracking_error))
                .flatten(),
            judged_cycles: judged.len(),
            worst_violation: worst,
            worst_boundary: wb.map(str::to_string),
            min_distances: (0..if r.records.is_empty() {
                0
            } else {
                r.boundaries.len()
            })
                .map(|b| Closest {
                    boundary: r.boundaries[b].clone(),
                    distance: r.min_distance(b),
                    unit: r.boundary_shapes.get(b).map_or("m", |s| s.unit()),
                })
                .collect(),
            peak_forces: (0..r.boundaries.len())
                .filter_map(|b| {
                    let unit = r.boundary_shapes.get(b)?.force_unit()?;
                    Some(PeakForce {
                        boundary: r.boundaries[b].clone(),
                        force: r.peak_force(b)?,
                        unit,
                    })
                })
                .collect(),
            step_us_p50: percentile(&times, 0.5),
            step_us_p99: percentile(&times, 0.99),
            step_us_max: times.last().copied().unwrap_or(0.0),
            fill_us_p50: percentile(&fill, 0.5),
            fill_us_p99: percentile(&fill, 0.99),
            fill_us_max: fill.last().copied().unwrap_or(0.0),
            solve_us_p50: percentile(&solve, 0.5),
            solve_us_p99: percentile(&solve, 0.99),
            solve_us_max: solve.last().copied().unwrap_or(0.0),
            iterations_mean: r.records.iter().map(|c| c.iterations as f64).sum::<f64>() / n,
            iterations_max: r.records.iter().map(|c| c.iterations).max().unwrap_or(0),
            statuses,
            first_failure: r.failures.first().map(|f| {
                format!(
                    "cycle {}: {}; fixtures named: [{}]; command x = {:?} (no motion)",
                    f.cycle,
                    f.why,
                    f.fixtures.join(", "),
                    f.command
                )
            }),
            blocked_cycles: r.blocked_cycles,
            blocked_recoveries: (r.blocked_cycles > 0).then(|| {
                let held = if r.holding_fixtures.is_empty() {
                    String::new()
                } else {
                    format!("; held by each other: {}", r.holding_fixtures.join(", "))
                };
                format!(
                    "{} in {} of {} cycles (status OK, no push-out granted){held}",
                    r.blocked_fixtures.join(", "),
                    r.blocked_cycles,
                    r.records.len()
                )
            }),
        }
    }
}

/// A number in short form: plain for ordinary magnitudes, in scientific notation when very large or small
/// (1e308, not 309 digits); zero without a sign.
pub fn short(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else if !v.is_finite() || (1e-4..1e6).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// `v` with `decimals` decimals; scientific beyond 1e6, and never `-0.000`.
fn fixed(v: f64, decimals: usize) -> String {
    if v.is_finite() && v.abs() >= 1e6 {
        return format!("{v:.3e}");
    }
    let s = format!("{v:.decimals$}");
    match s.strip_prefix('-') {
        Some(rest) if rest.chars().all(|c| c == '0' || c == '.') => rest.to_string(),
        _ => s,
    }
}

/// A distance in the unit the table shows it in: m as mm, rad as mrad, rad/s as mrad/s.
fn in_table_unit(v: f64, unit: &str) -> String {
    let shown = match unit {
        "rad" => "mrad",
        "rad/s" => "mrad/s",
        _ => "mm",
    };
    format!("{} {shown}", fixed(v * 1e3, 3))
}

fn mm(v: Option<f64>) -> String {
    v.map(|x| fixed(x * 1e3, 3)).unwrap_or_else(|| "-".into())
}

/// The table of one or more runs, as text. Lengths are in mm and times in microseconds (the JSON summary
/// keeps SI units: m, rad, s); each column is as wide as its widest cell.
pub fn table(summaries: &[Summary]) -> String {
    let header = [
        "scenario",
        "cycles",
        "failed",
        "tracking rms / max (mm)",
        "worst violation",
        "step us p50 / p99 / max",
        "fill / solve us p50",
        "iters avg/max",
        "statuses",
    ];
    let mut rows: Vec<[String; 9]> = Vec::with_capacity(summaries.len());
    for m in summaries {
        let viol = if m.worst_violation > 0.0 {
            let unit = m
                .min_distances
                .iter()
                .find(|c| Some(&c.boundary) == m.worst_boundary.as_ref())
                .map_or("m", |c| c.unit);
            format!(
                "{} ({})",
                in_table_unit(m.worst_violation, unit),
                m.worst_boundary.as_deref().unwrap_or("?")
            )
        } else {
            "none".into()
        };
        let statuses: Vec<String> = m
            .statuses
            .iter()
            .map(|(s, n)| format!("{s} x{n}"))
            .collect();
        rows.push([
            m.name.clone(),
            m.cycles.to_string(),
            m.failed_cycles.to_string(),
            format!("{} / {}", mm(m.tracking_rms), mm(m.tracking_max)),
            viol,
            format!(
                "{} / {} / {}",
                fixed(m.step_us_p50, 1),
                fixed(m.step_us_p99, 1),
                fixed(m.step_us_max, 1)
            ),
            format!("{} / {}", fixed(m.fill_us_p50, 1), fixed(m.solve_us_p50, 1)),
            format!("{}/{}", fixed(m.iterations_mean, 1), m.iterations_max),
            statuses.join(", "),
        ]);
    }
    let mut width = header.map(str::len);
    for r in &rows {
        for (w, c) in width.iter_mut().zip(r) {
            *w = (*w).max(c.chars().count());
        }
    }
    let mut s = String::new();
    let line = |s: &mut String, cells: &[&str]| {
        for (i, c) in cells.iter().enumerate() {
            let w = width[i];
            let _ = match i {
                0 => write!(s, "{c:<w$}"),
                8 => write!(s, "  {c}"),
                _ => write!(s, " {c:>w$}"),
            };
        }
        s.push('\n');
    };
    line(&mut s, &header);
    for r in &rows {
        line(&mut s, &r.each_ref().map(String::as_str));
    }
    for m in summaries {
        let d: Vec<String> = m
            .min_distances
            .iter()
            .map(|c| format!("{} {}", c.boundary, in_table_unit(c.distance, c.unit)))
            .collect();
        if !d.is_empty() {
            let _ = writeln!(s, "  {}: closest approach: {}", m.name, d.join(", "));
        }
        let f: Vec<String> = m
            .peak_forces
            .iter()
            .map(|p| {
                let force = if p.force == 0.0 {
                    "0".to_string()
                } else {
                    format!("{:.3e}", p.force)
                };
                format!("{} {force} {}", p.boundary, p.unit)
            })
            .collect();
        if !f.is_empty() {
            let _ = writeln!(s, "  {}: peak force: {}", m.name, f.join(", "));
        }
        if let Some(f) = &m.first_failure {
            let _ = writeln!(s, "  {}: failure report: {f}", m.name);
        }
        if let Some(b) = &m.blocked_recoveries {
            let _ = writeln!(s, "  {}: blocked recovery: {b}", m.name);
        }
    }
    s
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> Error + '_ {
    move |source| Error::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// `dir/NAME.EXT`, refusing a name that is not a plain file name (see [`check_name`]).
pub(crate) fn output_path(dir: &Path, name: &str, ext: &str) -> Result<PathBuf, Error> {
    check_name(name).map_err(|message| Error::Scenario {
        scenario: name.to_string(),
        fixture: None,
        field: Some("name".into()),
        message,
    })?;
    Ok(dir.join(format!("{name}.{ext}")))
}

/// A fixture's name as a CSV column name: lower case, every run of other characters one `_`.
fn snake_case(name: &str) -> String {
    let mut out = String::with_capacity(name.len());
    for c in name.chars() {
        if c.is_ascii_alphanumeric() {
            out.push(c.to_ascii_lowercase());
        } else if !out.ends_with('_') {
            out.push('_');
        }
    }
    out.trim_matches('_').to_string()
}

/// The CSV log's header: snake_case names, each with its unit (`_m`, `_s`, `_us`, `_n`, `_rad`,
/// `_rad_per_s`; a region fixture's force `force_NAME_obj_per_m` or `_obj_per_rad`, see
/// [`Boundary::fixture_force`](crate::boundary::Boundary::fixture_force)).
pub fn csv_header(r: &RunResult) -> String {
    let goal = r.goal.unwrap_or("target");
    let mut s = String::from(
        "cycle,t_s,status,iterations,step_us,fill_us,solve_us,tool_x_m,tool_y_m,tool_z_m",
    );
    for axis in ["x", "y", "z"] {
        let _ = write!(s, ",{goal}_{axis}_m");
    }
    s.push_str(",tracking_error_m,force_x_n,force_y_n,force_z_n");
    for (k, b) in r.boundaries.iter().enumerate() {
        let unit = match r.boundary_shapes.get(k).map_or("m", |b| b.unit()) {
            "rad/s" => "rad_per_s",
            u => u,
        };
        let _ = write!(s, ",dist_{}_{unit}", snake_case(b));
    }
    for (k, b) in r.boundaries.iter().enumerate() {
        if let Some(unit) = r.boundary_shapes.get(k).and_then(|b| b.force_unit()) {
            let _ = write!(s, ",force_{}_{}", snake_case(b), unit.replace('/', "_per_"));
        }
    }
    s
}

/// Writes the CSV log of every cycle to `dir/NAME.csv` and returns the path. SI units (m, s, N, rad),
/// times in microseconds; a missing target is `NaN`.
pub fn write_csv(r: &RunResult, dir: &Path) -> Result<PathBuf, Error> {
    let path = output_path(dir, &r.name, "csv")?;
    let mut s = String::with_capacity(r.records.len().saturating_mul(176));
    s.push_str(&csv_header(r));
    s.push('\n');
    for (k, c) in r.records.iter().enumerate() {
        let g = c.target.unwrap_or([f64::NAN; 3]);
        let _ = write!(
            s,
            "{k},{},{},{},{},{},{}",
            fixed(c.t, 4),
            c.status,
            c.iterations,
            fixed(c.step_us, 2),
            fixed(c.fill_us, 2),
            fixed(c.solve_us, 2),
        );
        for v in c.tool.iter().chain(&g) {
            let _ = write!(s, ",{}", fixed(*v, 6));
        }
        let _ = write!(s, ",{:.6e}", c.tracking_error);
        for v in &c.force {
            let _ = write!(s, ",{}", fixed(*v, 3));
        }
        for b in 0..r.boundaries.len() {
            let _ = write!(s, ",{:.6e}", r.distance(k, b));
        }
        for b in 0..r.boundaries.len() {
            if r.boundary_shapes
                .get(b)
                .and_then(|b| b.force_unit())
                .is_some()
            {
                let _ = write!(s, ",{:.6e}", r.force(k, b));
            }
        }
        s.push('\n');
    }
    std::fs::write(&path, s).map_err(io(&path))?;
    Ok(path)
}

/// Draws `dir/NAME.svg` (see [`crate::plot`]) and returns the path.
pub fn write_svg(r: &RunResult, dir: &Path) -> Result<PathBuf, Error> {
    let path = output_path(dir, &r.name, "svg")?;
    crate::plot::draw(r, &path).map_err(|e| Error::Plot(e.to_string()))?;
    Ok(path)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::{RunOptions, run_scenario};
    use crate::{Scenario, Summary};

    fn short_run(name: &str, cycles: usize) -> RunResult {
        let options = RunOptions {
            cycles: Some(cycles),
            backend: None,
        };
        run_scenario(&Scenario::load(name).unwrap(), &options).unwrap()
    }

    #[test]
    fn numbers_never_print_minus_zero_or_in_full() {
        assert_eq!(fixed(-1e-7, 3), "0.000");
        assert_eq!(fixed(-1.5, 1), "-1.5");
        assert_eq!(fixed(1e308, 3), "1.000e308");
        assert_eq!(short(1e-310), "1e-310");
    }

    #[test]
    fn csv_columns_are_snake_case_with_units() {
        let header = csv_header(&short_run("teleoperation", 2));
        assert!(!header.contains(' '), "{header}");
        for column in [
            "t_s",
            "tool_x_m",
            "target_z_m",
            "force_y_n",
            "dist_table_m",
            "dist_tube_m",
            "dist_joint_limits_rad",
            "dist_joint_velocity_limits_rad_per_s",
            "force_table_obj_per_m",
            "force_tube_obj_per_m",
            "force_joint_limits_obj_per_rad",
        ] {
            assert!(header.split(',').any(|c| c == column), "{column}: {header}");
        }
        assert!(!header.contains("force_joint_velocity_limits"), "{header}");
        let hand = csv_header(&short_run("cooperative", 2));
        assert!(hand.contains(",hand_x_m,"), "{hand}");
    }

    #[test]
    fn table_columns_hold_their_cells_and_units_are_named() {
        let runs = [short_run("teleoperation", 50), short_run("cooperative", 50)];
        let summaries: Vec<Summary> = runs.iter().map(Summary::of).collect();
        let text = table(&summaries);
        let lines: Vec<&str> = text.lines().collect();
        let status_at = lines[0].find("  statuses").unwrap();
        for row in &lines[1..3] {
            assert_eq!(row.find("  OK x"), Some(status_at), "{text}");
        }
        let closest = lines
            .iter()
            .find(|l| l.starts_with("  teleoperation: closest approach"))
            .unwrap();
        assert!(
            closest.contains(" mm") && closest.contains(" mrad,"),
            "{closest}"
        );
        assert!(closest.contains(" mrad/s"), "{closest}");
        assert!(!text.contains("-0.000"), "{text}");
    }
}
