//! What a user sees after a run: the summary table, the CSV log of every cycle, the SVG plots and the JSON
//! summary.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use plotters::prelude::*;
use serde::Serialize;

use crate::Error;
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
    pub min_distances: Vec<(String, f64)>,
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
            min_distances: (0..r.boundaries.len())
                .map(|b| (r.boundaries[b].clone(), r.min_distance(b)))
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
        }
    }
}

fn mm(v: Option<f64>) -> String {
    v.map(|x| format!("{:.3} mm", x * 1e3))
        .unwrap_or_else(|| "-".into())
}

/// The table of one or more runs, as text.
pub fn table(summaries: &[Summary]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:<18} {:>6} {:>6} {:>22} {:>24} {:>26} {:>18} {:>10}  statuses",
        "scenario",
        "cycles",
        "failed",
        "tracking rms / max",
        "worst violation",
        "step us p50 / p99 / max",
        "fill / solve p50",
        "iters avg/max"
    );
    for m in summaries {
        let viol = if m.worst_violation > 0.0 {
            format!(
                "{:.4} mm ({})",
                m.worst_violation * 1e3,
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
        let _ = writeln!(
            s,
            "{:<18} {:>6} {:>6} {:>22} {:>24} {:>26} {:>18} {:>10}  {}",
            m.name,
            m.cycles,
            m.failed_cycles,
            format!("{} / {}", mm(m.tracking_rms), mm(m.tracking_max)),
            viol,
            format!(
                "{:.1} / {:.1} / {:.1}",
                m.step_us_p50, m.step_us_p99, m.step_us_max
            ),
            format!("{:.1} / {:.1}", m.fill_us_p50, m.solve_us_p50),
            format!("{:.1}/{}", m.iterations_mean, m.iterations_max),
            statuses.join(", ")
        );
    }
    for m in summaries {
        let d: Vec<String> = m
            .min_distances
            .iter()
            .map(|(n, d)| format!("{n} {:.3}", d * 1e3))
            .collect();
        let _ = writeln!(
            s,
            "  {}: closest approach (mm or mrad, mrad/s): {}",
            m.name,
            d.join(", ")
        );
        if let Some(f) = &m.first_failure {
            let _ = writeln!(s, "  {}: failure report: {f}", m.name);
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

/// Writes the CSV log of every cycle to `dir/NAME.csv` and returns the path.
pub fn write_csv(r: &RunResult, dir: &Path) -> Result<PathBuf, Error> {
    let path = dir.join(format!("{}.csv", r.name));
    let mut s = String::with_capacity(r.records.len() * 176);
    s.push_str("cycle,t,status,iterations,step_us,fill_us,solve_us,tool_x,tool_y,tool_z,target_x,target_y,target_z,tracking_error,fx,fy,fz");
    for b in &r.boundaries {
        let _ = write!(s, ",dist_{b}");
    }
    s.push('\n');
    for (k, c) in r.records.iter().enumerate() {
        let g = c.target.unwrap_or([f64::NAN; 3]);
        let _ = write!(
            s,
            "{k},{:.4},{},{},{:.2},{:.2},{:.2},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6e},{:.3},{:.3},{:.3}",
            c.t,
            c.status,
            c.iterations,
            c.step_us,
            c.fill_us,
            c.solve_us,
            c.tool[0],
            c.tool[1],
            c.tool[2],
            g[0],
            g[1],
            g[2],
            c.tracking_error,
            c.force[0],
            c.force[1],
            c.force[2]
        );
        for b in 0..r.boundaries.len() {
            let _ = write!(s, ",{:.6e}", r.distance(k, b));
        }
        s.push('\n');
    }
    std::fs::write(&path, s).map_err(io(&path))?;
    Ok(path)
}

const COLORS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
];

/// Draws `dir/NAME.svg`: the distance to each boundary over time (top) and the tool's path against the
/// target's in the scenario's plot plane (bottom). Returns the path.
pub fn write_svg(r: &RunResult, dir: &Path) -> Result<PathBuf, Error> {
    let path = dir.join(format!("{}.svg", r.name));
    draw(r, &path).map_err(|e| Error::Plot(e.to_string()))?;
    Ok(path)
}

fn draw(r: &RunResult, path: &Path) -> Result<(), Box<dyn std::error::Error>> {
    let root = SVGBackend::new(path, (900, 900)).into_drawing_area();
    root.fill(&WHITE)?;
    let (top, bottom) = root.split_vertically(430);
    let t_end = r.records.last().map(|c| c.t).unwrap_or(1.0).max(r.dt);
    // Distances, in mm (joint boundaries in mrad or mrad/s), clipped to a readable range.
    let nb = r.boundaries.len();
    let cap = 60.0;
    let mut lo = 0.0f64;
    let mut hi = 1.0f64;
    for d in &r.distances {
        let v = (d * 1e3).clamp(-cap, cap);
        lo = lo.min(v);
        hi = hi.max(v);
    }
    let mut chart = ChartBuilder::on(&top)
        .caption(
            format!(
                "{}: distance to each boundary (mm; joints: mrad, mrad/s)",
                r.name
            ),
            ("sans-serif", 18),
        )
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(50)
        .build_cartesian_2d(0.0..t_end, (lo - 1.0)..(hi + 1.0))?;
    chart.configure_mesh().x_desc("t (s)").draw()?;
    chart.draw_series(LineSeries::new(
        [(0.0, 0.0), (t_end, 0.0)],
        BLACK.stroke_width(1),
    ))?;
    for b in 0..nb {
        let c = COLORS[b % COLORS.len()];
        chart
            .draw_series(LineSeries::new(
                r.records
                    .iter()
                    .enumerate()
                    .map(|(k, rec)| (rec.t, (r.distance(k, b) * 1e3).clamp(-cap, cap))),
                c.stroke_width(2),
            ))?
            .label(r.boundaries[b].clone())
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 15, y)], c.stroke_width(2)));
    }
    if nb > 0 {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()?;
    }
    // Paths.
    let (i, j, names) = match r.plot_plane.as_str() {
        "xy" => (0, 1, ("x (m)", "y (m)")),
        "yz" => (1, 2, ("y (m)", "z (m)")),
        _ => (0, 2, ("x (m)", "z (m)")),
    };
    let mut pts: Vec<(f64, f64)> = r.records.iter().map(|c| (c.tool[i], c.tool[j])).collect();
    pts.extend(
        r.records
            .iter()
            .filter_map(|c| c.target.map(|g| (g[i], g[j]))),
    );
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for &(x, y) in &pts {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    let pad = 0.05 * (x1 - x0).max(y1 - y0).max(1e-3);
    let mut chart = ChartBuilder::on(&bottom)
        .caption(
            "tool path (blue) against the target's (red, dashed)",
            ("sans-serif", 18),
        )
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(50)
        .build_cartesian_2d((x0 - pad)..(x1 + pad), (y0 - pad)..(y1 + pad))?;
    chart
        .configure_mesh()
        .x_desc(names.0)
        .y_desc(names.1)
        .draw()?;
    let target: Vec<(f64, f64)> = r
        .records
        .iter()
        .filter_map(|c| c.target.map(|g| (g[i], g[j])))
        .collect();
    if !target.is_empty() {
        chart
            .draw_series(DashedLineSeries::new(
                target,
                6,
                4,
                COLORS[1].stroke_width(2),
            ))?
            .label("target")
            .legend(|(x, y)| PathElement::new([(x, y), (x + 15, y)], COLORS[1].stroke_width(2)));
    }
    chart
        .draw_series(LineSeries::new(
            r.records.iter().map(|c| (c.tool[i], c.tool[j])),
            COLORS[0].stroke_width(2),
        ))?
        .label("tool")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 15, y)], COLORS[0].stroke_width(2)));
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()?;
    root.present()?;
    Ok(())
}
