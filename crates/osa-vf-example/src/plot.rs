//! The SVG plot of a run: the distance to each Cartesian boundary over time (mm), the joint margins over
//! time (rad, rad/s), each panel on its own scale, and the tool's path against the target's (or the hand's)
//! in the scenario's plot plane, with the boundaries drawn, at equal aspect. Legends sit beside the
//! panels, never on the curves. Non-finite values are left out (a gap in the line), so any run plots.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::boundary::{Boundary, Shape};
use crate::sim::RunResult;

type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;
type Res = Result<(), Box<dyn std::error::Error>>;

const WIDTH: u32 = 960;
/// How far from the path (m) a boundary is still drawn into the path panel's view.
const NEAR: f64 = 0.05;
const LEGEND: u32 = 220;
const TOOL: RGBColor = RGBColor(31, 119, 180);
const GOAL: RGBColor = RGBColor(214, 39, 40);
const BOUNDARY: [RGBColor; 6] = [
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
    RGBColor(140, 86, 75),
    RGBColor(127, 127, 127),
];

fn boundary_color(b: usize) -> RGBColor {
    BOUNDARY[b % BOUNDARY.len()]
}

/// An axis label: the value rounded to a micro-unit, in its shortest form, never `-0`.
fn tick(v: &f64) -> String {
    let r = (v * 1e6).round() / 1e6;
    if r == 0.0 {
        "0".into()
    } else if r.is_finite() && r.abs() < 1e6 {
        format!("{r}")
    } else {
        format!("{v:.2e}")
    }
}

/// A finite range holding every finite value and 0, padded by 5% (at least `min_span` wide).
fn range(values: impl Iterator<Item = f64>, min_span: f64) -> (f64, f64) {
    let (mut lo, mut hi) = (0.0f64, 0.0f64);
    // Values beyond 1e150 are drawn at the border: a range that wide has no finite width.
    for v in values.filter(|v| v.is_finite() && v.abs() < 1e150) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    let span = (hi - lo).max(min_span);
    let mid = 0.5 * (lo + hi);
    let (lo, hi) = (mid - 0.55 * span, mid + 0.55 * span);
    if lo.is_finite() && hi.is_finite() {
        (lo, hi)
    } else {
        (-1.0, 1.0)
    }
}

/// A view: the x and y ranges of a chart.
type View = ((f64, f64), (f64, f64));

/// The maximal runs of finite points, each point clamped to the view widened by its size on every side:
/// a line is drawn per run, so NaN or infinity leave a gap, and a point far outside the view is drawn at
/// its border (plotters' pixel arithmetic overflows on points very far out).
fn finite_runs(points: impl Iterator<Item = (f64, f64)>, view: View) -> Vec<Vec<(f64, f64)>> {
    let clamp = |v: f64, (lo, hi): (f64, f64)| v.clamp(lo - (hi - lo), hi + (hi - lo));
    let mut runs = vec![Vec::new()];
    for (x, y) in points {
        if x.is_finite() && y.is_finite() {
            runs.last_mut()
                .expect("one run at least")
                .push((clamp(x, view.0), clamp(y, view.1)));
        } else if !runs.last().expect("one run at least").is_empty() {
            runs.push(Vec::new());
        }
    }
    runs.retain(|r| !r.is_empty());
    runs
}

/// Legend entries drawn beside a panel: a line in the entry's colour (dashed entries get a gap) and the
/// label.
fn legend(area: &Area, entries: &[(String, RGBColor, bool)]) -> Res {
    for (k, (label, color, dashed)) in entries.iter().enumerate() {
        let y = 40 + 22 * k as i32;
        if *dashed {
            area.draw(&PathElement::new([(8, y), (16, y)], color.stroke_width(2)))?;
            area.draw(&PathElement::new([(22, y), (30, y)], color.stroke_width(2)))?;
        } else {
            area.draw(&PathElement::new([(8, y), (30, y)], color.stroke_width(2)))?;
        }
        area.draw(&Text::new(label.clone(), (36, y - 7), ("sans-serif", 14)))?;
    }
    Ok(())
}

/// Draws the plot of `r` into `path`.
pub fn draw(r: &RunResult, path: &Path) -> Res {
    let svg = draw_to_string(r)?;
    std::fs::write(path, svg)?;
    Ok(())
}

/// The plot of `r` as SVG text.
pub fn draw_to_string(r: &RunResult) -> Result<String, Box<dyn std::error::Error>> {
    let cartesian: Vec<usize> = (0..r.boundaries.len())
        .filter(|&b| r.boundary_shapes.get(b).is_some_and(|s| s.unit() == "m"))
        .collect();
    let joint: Vec<usize> = (0..r.boundaries.len())
        .filter(|&b| r.boundary_shapes.get(b).is_some_and(|s| s.unit() != "m"))
        .collect();
    let panel = 260u32;
    let path_height = 560u32;
    let height =
        path_height + panel * (!cartesian.is_empty() as u32 + !joint.is_empty() as u32) + 10;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (WIDTH, height)).into_drawing_area();
        render(r, &root, &cartesian, &joint, panel)?;
    }
    Ok(svg)
}

fn render(r: &RunResult, root: &Area, cartesian: &[usize], joint: &[usize], panel: u32) -> Res {
    root.fill(&WHITE)?;
    if r.records.is_empty() {
        root.draw(&Text::new(
            format!("{}: no cycle was run, nothing to plot", r.name),
            (20, 20),
            ("sans-serif", 18),
        ))?;
        root.present()?;
        return Ok(());
    }
    let mut rest = root.clone();
    if !cartesian.is_empty() {
        let (top, below) = rest.split_vertically(panel);
        distance_panel(
            r,
            &top,
            cartesian,
            1e3,
            "distance to each Cartesian boundary (mm, positive: allowed)",
            "mm",
            0.2,
        )?;
        rest = below;
    }
    if !joint.is_empty() {
        let (top, below) = rest.split_vertically(panel);
        distance_panel(
            r,
            &top,
            joint,
            1.0,
            "joint margins: limits (rad), speeds (rad/s)",
            "rad, rad/s",
            0.01,
        )?;
        rest = below;
    }
    path_panel(r, &rest)?;
    root.present()?;
    Ok(())
}

fn distance_panel(
    r: &RunResult,
    area: &Area,
    which: &[usize],
    scale: f64,
    caption: &str,
    unit: &str,
    min_span: f64,
) -> Res {
    let (plot, side) = area.split_horizontally(WIDTH - LEGEND);
    let t_end = r.records.last().map_or(0.0, |c| c.t).max(r.dt);
    let t_end = if t_end.is_finite() { t_end } else { 1.0 };
    let nb = r.boundaries.len();
    let (lo, hi) = range(
        which
            .iter()
            .flat_map(|&b| (0..r.records.len()).map(move |k| r.distances[k * nb + b] * scale)),
        min_span,
    );
    let mut chart = ChartBuilder::on(&plot)
        .caption(format!("{}: {caption}", r.name), ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..t_end, lo..hi)?;
    chart
        .configure_mesh()
        .x_desc("t (s)")
        .y_desc(unit)
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .draw()?;
    chart.draw_series(LineSeries::new([(0.0, 0.0), (t_end, 0.0)], BLACK))?;
    let mut entries = Vec::new();
    for &b in which {
        let c = boundary_color(b);
        let points = r
            .records
            .iter()
            .enumerate()
            .map(|(k, rec)| (rec.t, r.distances[k * nb + b] * scale));
        for run in finite_runs(points, ((0.0, t_end), (lo, hi))) {
            chart.draw_series(LineSeries::new(run, c.stroke_width(2)))?;
        }
        entries.push((r.boundaries[b].clone(), c, false));
    }
    legend(&side, &entries)
}

/// The plot plane's two axes and their names.
fn plane_axes(plane: &str) -> (usize, usize, usize, &'static str, &'static str) {
    match plane {
        "xy" => (0, 1, 2, "x (m)", "y (m)"),
        "yz" => (1, 2, 0, "y (m)", "z (m)"),
        _ => (0, 2, 1, "x (m)", "z (m)"),
    }
}

/// The part of the line {c + s d} inside the rectangle (Liang-Barsky), if any.
fn clip_line(
    c: (f64, f64),
    d: (f64, f64),
    x: (f64, f64),
    y: (f64, f64),
) -> Option<[(f64, f64); 2]> {
    let (mut s0, mut s1) = (f64::NEG_INFINITY, f64::INFINITY);
    for (p, dp, lo, hi) in [(c.0, d.0, x.0, x.1), (c.1, d.1, y.0, y.1)] {
        if dp.abs() < 1e-15 {
            if p < lo || p > hi {
                return None;
            }
        } else {
            let (a, b) = ((lo - p) / dp, (hi - p) / dp);
            s0 = s0.max(a.min(b));
            s1 = s1.min(a.max(b));
        }
    }
    (s0 < s1 && s0.is_finite() && s1.is_finite()).then_some([
        (c.0 + s0 * d.0, c.1 + s0 * d.1),
        (c.0 + s1 * d.0, c.1 + s1 * d.1),
    ])
}

/// The boundary's trace in the plot plane (at the third coordinate `w`), as polylines, or nothing when it
/// does not cross the view.
fn trace(
    b: &Boundary,
    (i, j, k): (usize, usize, usize),
    w: f64,
    view: ((f64, f64), (f64, f64)),
) -> Vec<Vec<(f64, f64)>> {
    let circle = |c: (f64, f64), e1: (f64, f64), r1: f64, e2: (f64, f64), r2: f64| {
        (0..=96)
            .map(|n| {
                let t = n as f64 / 96.0 * std::f64::consts::TAU;
                let (a, s) = (r1 * t.cos(), r2 * t.sin());
                (c.0 + a * e1.0 + s * e2.0, c.1 + a * e1.1 + s * e2.1)
            })
            .collect::<Vec<_>>()
    };
    match &b.shape {
        Shape::Plane { normal, point } => {
            let (ni, nj) = (normal[i], normal[j]);
            let l = ni.hypot(nj);
            if l < 1e-9 {
                return Vec::new();
            }
            // n_i x + n_j y = n . p0 - n_k w: its point nearest the origin, and its direction.
            let c = (normal.dot(point) - normal[k] * w) / l;
            let base = (c * ni / l, c * nj / l);
            clip_line(base, (-nj / l, ni / l), view.0, view.1)
                .map(|s| vec![s.to_vec()])
                .unwrap_or_default()
        }
        Shape::Cylinder {
            point,
            axis,
            radius,
            ..
        } => {
            let ak = axis[k];
            let proj = (axis[i], axis[j]);
            let pl = proj.0.hypot(proj.1);
            if ak.abs() > 1e-3 {
                // The section by the plot plane: an ellipse about where the axis crosses it.
                let s = (w - point[k]) / ak;
                let c = (point[i] + s * axis[i], point[j] + s * axis[j]);
                let u = if pl > 1e-12 {
                    (proj.0 / pl, proj.1 / pl)
                } else {
                    (0.0, 1.0)
                };
                let e1 = (-u.1, u.0);
                vec![circle(c, e1, *radius, u, radius / ak.abs())]
            } else {
                // The axis is parallel to the plot plane: two lines, where the tube meets it.
                let delta = w - point[k];
                if delta.abs() > *radius || pl < 1e-12 {
                    return Vec::new();
                }
                let off = (radius * radius - delta * delta).sqrt();
                let u = (proj.0 / pl, proj.1 / pl);
                let e1 = (-u.1, u.0);
                [-off, off]
                    .iter()
                    .filter_map(|o| {
                        let c = (point[i] + o * e1.0, point[j] + o * e1.1);
                        clip_line(c, u, view.0, view.1).map(|s| s.to_vec())
                    })
                    .collect()
            }
        }
        Shape::Box { center, half } => {
            let (x0, x1) = (center[i] - half[i], center[i] + half[i]);
            let (y0, y1) = (center[j] - half[j], center[j] + half[j]);
            vec![vec![(x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0)]]
        }
        Shape::Rcm { point, tolerance } => {
            let c = (point[i], point[j]);
            vec![circle(c, (1.0, 0.0), *tolerance, (0.0, 1.0), *tolerance)]
        }
        _ => Vec::new(),
    }
}

fn path_panel(r: &RunResult, area: &Area) -> Res {
    let (plot, side) = area.split_horizontally(WIDTH - LEGEND);
    let (i, j, k, xname, yname) = plane_axes(&r.plot_plane);
    let tool: Vec<(f64, f64)> = r.records.iter().map(|c| (c.tool[i], c.tool[j])).collect();
    let goal: Vec<(f64, f64)> = r
        .records
        .iter()
        .filter_map(|c| c.target.map(|g| (g[i], g[j])))
        .collect();
    let finite: Vec<(f64, f64)> = tool
        .iter()
        .chain(&goal)
        .copied()
        .filter(|p| p.0.is_finite() && p.1.is_finite())
        .collect();
    let plane = format!("{}-{} plane", &xname[..1], &yname[..1]);
    if finite.is_empty() {
        plot.draw(&Text::new(
            format!("{}: no finite tool position to plot", r.name),
            (20, 20),
            ("sans-serif", 18),
        ))?;
        return Ok(());
    }
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for &(x, y) in &finite {
        (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
    }
    let w = {
        let third: Vec<f64> = r
            .records
            .iter()
            .map(|c| c.tool[k])
            .filter(|v| v.is_finite())
            .collect();
        third.iter().sum::<f64>() / third.len().max(1) as f64
    };
    // Boundaries within reach of the path widen the view so that they show: a line's nearest point to
    // the path's centre, a closed curve's points within that reach.
    let near = (x1 - x0).max(y1 - y0).max(NEAR);
    let reach = ((x0 - near, x1 + near), (y0 - near, y1 + near));
    let centre = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    let inside = |p: &(f64, f64)| {
        p.0 >= reach.0.0 && p.0 <= reach.0.1 && p.1 >= reach.1.0 && p.1 <= reach.1.1
    };
    let mut extra = Vec::new();
    for shape in &r.boundary_shapes {
        for line in trace(shape, (i, j, k), w, reach) {
            if let [a, b] = line[..] {
                let d = (b.0 - a.0, b.1 - a.1);
                let l2 = (d.0 * d.0 + d.1 * d.1).max(f64::MIN_POSITIVE);
                let s = (((centre.0 - a.0) * d.0 + (centre.1 - a.1) * d.1) / l2).clamp(0.0, 1.0);
                extra.push((a.0 + s * d.0, a.1 + s * d.1));
            } else {
                extra.extend(line.iter().copied().filter(inside));
            }
        }
    }
    for &(x, y) in &extra {
        (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
    }
    // Equal aspect: metres per pixel the same on both axes, the view at least 2 cm across.
    let (pw, ph) = plot.dim_in_pixel();
    let (pw, ph) = ((pw as f64 - 80.0).max(10.0), (ph as f64 - 75.0).max(10.0));
    let span = ((x1 - x0) / pw).max((y1 - y0) / ph).max(0.02 / pw.min(ph)) * 1.15;
    let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    let view = (
        (cx - 0.5 * span * pw, cx + 0.5 * span * pw),
        (cy - 0.5 * span * ph, cy + 0.5 * span * ph),
    );
    if !(view.0.0.is_finite()
        && view.0.1.is_finite()
        && view.1.0.is_finite()
        && view.1.1.is_finite())
    {
        plot.draw(&Text::new(
            format!("{}: the tool's positions are too large to plot", r.name),
            (20, 20),
            ("sans-serif", 18),
        ))?;
        return Ok(());
    }
    let mut entries = Vec::new();
    let mut drawn_boundaries = Vec::new();
    let mut chart_traces = Vec::new();
    for (b, shape) in r.boundary_shapes.iter().enumerate() {
        let t = trace(shape, (i, j, k), w, view);
        if !t.is_empty() {
            entries.push((shape.name.clone(), boundary_color(b), false));
            drawn_boundaries.push(shape.name.clone());
            chart_traces.push((t, boundary_color(b)));
        }
    }
    let tool_finite: Vec<(f64, f64)> = tool
        .iter()
        .copied()
        .filter(|p| p.0.is_finite() && p.1.is_finite())
        .collect();
    let moved = tool_finite
        .iter()
        .any(|p| (p.0 - tool_finite[0].0).hypot(p.1 - tool_finite[0].1) > 1e-6);
    let tool_label = match (tool_finite.is_empty(), moved) {
        (true, _) => "tool (no finite position)",
        (false, true) => "tool path",
        (false, false) => "tool (did not move)",
    };
    let goal_name = r.goal.unwrap_or("target");
    let mut what = vec![tool_label.to_string()];
    if !goal.is_empty() {
        what.push(format!("{goal_name} path"));
    }
    if !drawn_boundaries.is_empty() {
        what.push(format!("boundaries ({})", drawn_boundaries.join(", ")));
    }
    let mut chart = ChartBuilder::on(&plot)
        .caption(
            format!("{} in the {plane}", what.join(", ")),
            ("sans-serif", 18),
        )
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(70)
        .build_cartesian_2d(view.0.0..view.0.1, view.1.0..view.1.1)?;
    chart
        .configure_mesh()
        .x_desc(xname)
        .y_desc(yname)
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .draw()?;
    for (t, c) in chart_traces {
        for line in t.into_iter().flat_map(|l| finite_runs(l.into_iter(), view)) {
            chart.draw_series(LineSeries::new(line, c.stroke_width(2)))?;
        }
    }
    if !goal.is_empty() {
        for run in finite_runs(goal.iter().copied(), view) {
            chart.draw_series(DashedLineSeries::new(run, 6, 4, GOAL.stroke_width(2)))?;
        }
        entries.insert(0, (goal_name.to_string(), GOAL, true));
    }
    if moved {
        for run in finite_runs(tool.iter().copied(), view) {
            chart.draw_series(LineSeries::new(run, TOOL.stroke_width(2)))?;
        }
        entries.insert(0, ("tool".to_string(), TOOL, false));
    } else if let Some(&p) = tool_finite.first() {
        chart.draw_series(std::iter::once(Cross::new(p, 8, TOOL.stroke_width(3))))?;
        chart.draw_series(std::iter::once(Circle::new(p, 12, TOOL.stroke_width(1))))?;
        entries.insert(0, (tool_label.to_string(), TOOL, false));
    }
    legend(&side, &entries)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    #[test]
    fn ranges_are_finite_for_any_values() {
        assert_eq!(range(std::iter::empty(), 1.0), (-0.55, 0.55));
        assert_eq!(
            range([f64::NAN, f64::INFINITY].into_iter(), 1.0),
            (-0.55, 0.55)
        );
        let (lo, hi) = range([1e308, -1e308].into_iter(), 1.0);
        assert!(lo.is_finite() && hi.is_finite() && lo < hi);
        // A point far outside the view is drawn at its border (widened by the view's size).
        let runs = finite_runs([(0.0, 1e300)].into_iter(), ((0.0, 1.0), (0.0, 1.0)));
        assert_eq!(runs, vec![vec![(0.0, 2.0)]]);
    }

    #[test]
    fn gaps_at_non_finite_points() {
        let points = [(0.0, 1.0), (1.0, f64::NAN), (2.0, 2.0), (3.0, 3.0)];
        let runs = finite_runs(points.into_iter(), ((0.0, 3.0), (0.0, 3.0)));
        assert_eq!(runs, vec![vec![(0.0, 1.0)], vec![(2.0, 2.0), (3.0, 3.0)]]);
    }

    #[test]
    fn a_plane_trace_is_its_line_clipped_to_the_view() {
        let b = Boundary {
            name: "table".into(),
            shape: Shape::Plane {
                normal: Vector3::z(),
                point: Vector3::new(0.0, 0.0, 0.46),
            },
            cartesian: true,
        };
        // The y-z plane: z = 0.46 across the view.
        let t = trace(&b, (1, 2, 0), 0.3, ((-0.1, 0.1), (0.4, 0.5)));
        assert_eq!(t.len(), 1);
        for p in &t[0] {
            assert!(
                (p.1 - 0.46).abs() < 1e-12 && (p.0.abs() - 0.1).abs() < 1e-12,
                "{p:?}"
            );
        }
        // Out of view: nothing.
        assert!(trace(&b, (1, 2, 0), 0.3, ((-0.1, 0.1), (0.5, 0.6))).is_empty());
    }
}
