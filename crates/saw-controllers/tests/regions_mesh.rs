//! Mesh forbidden-region fixture: mesh validation, rows against finite differences of the point-triangle
//! distances (computed independently with parry), the varying row count, the upstream edge-normal bug,
//! modes, slack, and closed loops (a tool point driven into a box) on the test arm.
mod support;

use support::arm::{ArmState, CONFIGS, Q_HOME, arm_kinematics, arm_with_tool};
use support::closed_loop::simulate;
use support::finite_differences::{assert_close, gradient};
use support::objectives::Track;
use support::tableau::fixture_rows;

use nalgebra::{Isometry3, Vector3};
use parry3d_f64::math::Vector as PVector;
use parry3d_f64::query::PointQuery;
use parry3d_f64::shape::Triangle;
use saw_controllers::fixtures::MeshForbiddenRegion;
use saw_controllers::fixtures::kit::RECOVERY_SLACK_COST;
use saw_controllers::{Error, Fixture, Mode};

fn box_mesh(center: Vector3<f64>, h: Vector3<f64>) -> (Vec<Vector3<f64>>, Vec<[u32; 3]>) {
    // The same box as MeshForbiddenRegion::cuboid, built here by hand (outward counter-clockwise).
    let v = |x: f64, y: f64, z: f64| center + Vector3::new(x * h.x, y * h.y, z * h.z);
    let vertices = vec![
        v(-1., -1., -1.),
        v(1., -1., -1.),
        v(1., 1., -1.),
        v(-1., 1., -1.),
        v(-1., -1., 1.),
        v(1., -1., 1.),
        v(1., 1., 1.),
        v(-1., 1., 1.),
    ];
    let triangles = vec![
        [0, 2, 1],
        [0, 3, 2], // bottom (-z)
        [4, 5, 6],
        [4, 6, 7], // top (+z)
        [0, 1, 5],
        [0, 5, 4], // -y
        [2, 3, 7],
        [2, 7, 6], // +y
        [1, 2, 6],
        [1, 6, 5], // +x
        [0, 4, 7],
        [0, 7, 3], // -x
    ];
    (vertices, triangles)
}

fn pv(v: &Vector3<f64>) -> PVector {
    PVector::new(v.x, v.y, v.z)
}

/// Closest point of p on each triangle and its distance (parry's triangle projection).
fn triangle_points(
    v: &[Vector3<f64>],
    t: &[[u32; 3]],
    p: &Vector3<f64>,
) -> Vec<(Vector3<f64>, f64)> {
    t.iter()
        .map(|t| {
            let tri = Triangle::new(
                pv(&v[t[0] as usize]),
                pv(&v[t[1] as usize]),
                pv(&v[t[2] as usize]),
            );
            let c = tri.project_local_point(pv(p), false).point;
            let c = Vector3::new(c.x, c.y, c.z);
            (c, (c - p).norm())
        })
        .collect()
}

fn flange_p(q: &[f64]) -> Vector3<f64> {
    arm_kinematics(q).0.translation.vector
}

#[test]
fn cuboid_is_a_valid_closed_box() {
    let c = Vector3::new(0.3, -0.2, 0.5);
    let h = Vector3::new(0.1, 0.05, 0.2);
    let m = MeshForbiddenRegion::cuboid("k", c, h, 0.05).unwrap();
    assert_eq!(m.num_triangles(), 12);
    assert!((m.signed_distance(&c) + 0.05).abs() < 1e-12);
    assert!((m.signed_distance(&(c + Vector3::new(0.0, 0.0, 0.3))) - 0.1).abs() < 1e-12);
    let corner = c + h + Vector3::new(0.03, 0.04, 0.0);
    assert!((m.signed_distance(&corner) - 0.05).abs() < 1e-12);
    // The hand-built box is accepted too, and agrees.
    let (v, t) = box_mesh(c, h);
    let m2 = MeshForbiddenRegion::new("k", &v, &t, 0.05).unwrap();
    for p in [c, corner, c + Vector3::new(0.05, 0.0, 0.1)] {
        assert!((m.signed_distance(&p) - m2.signed_distance(&p)).abs() < 1e-12);
    }
}

#[test]
fn parameters_are_validated() {
    let bad =
        |r: Result<MeshForbiddenRegion, Error>| matches!(r, Err(Error::InvalidParameter { .. }));
    let c = Vector3::zeros();
    let h = Vector3::new(0.1, 0.1, 0.1);
    let (v, t) = box_mesh(c, h);
    assert!(MeshForbiddenRegion::new("k", &v, &t, 0.05).is_ok());
    assert!(
        bad(MeshForbiddenRegion::new("k", &v, &t[..11], 0.05)),
        "open mesh"
    );
    let flipped: Vec<[u32; 3]> = t.iter().map(|t| [t[0], t[2], t[1]]).collect();
    assert!(
        bad(MeshForbiddenRegion::new("k", &v, &flipped, 0.05)),
        "inward winding"
    );
    let mut one_flipped = t.clone();
    one_flipped[3] = [t[3][0], t[3][2], t[3][1]];
    assert!(
        bad(MeshForbiddenRegion::new("k", &v, &one_flipped, 0.05)),
        "inconsistent winding"
    );
    let mut out_of_range = t.clone();
    out_of_range[0][1] = 8;
    assert!(bad(MeshForbiddenRegion::new("k", &v, &out_of_range, 0.05)));
    let mut degenerate = t.clone();
    degenerate[0] = [0, 0, 1];
    assert!(bad(MeshForbiddenRegion::new("k", &v, &degenerate, 0.05)));
    let mut nan = v.clone();
    nan[2].y = f64::NAN;
    assert!(bad(MeshForbiddenRegion::new("k", &nan, &t, 0.05)));
    assert!(bad(MeshForbiddenRegion::new("k", &v, &[], 0.05)));
    assert!(bad(MeshForbiddenRegion::new("k", &v, &t, 0.0)));
    assert!(bad(MeshForbiddenRegion::new("k", &v, &t, f64::INFINITY)));
    assert!(bad(MeshForbiddenRegion::cuboid(
        "k",
        c,
        Vector3::new(0.1, 0.0, 0.1),
        0.05
    )));
    assert!(bad(MeshForbiddenRegion::cuboid(
        "k",
        c,
        Vector3::new(0.1, -0.1, 0.1),
        0.05
    )));
    assert!(bad(MeshForbiddenRegion::cuboid(
        "k",
        Vector3::new(f64::NAN, 0.0, 0.0),
        h,
        0.05
    )));
    let ok = || MeshForbiddenRegion::cuboid("k", c, h, 0.05).unwrap();
    assert!(bad(ok().with_margin(0.05)));
    assert!(bad(ok().with_margin(-0.01)));
    assert!(bad(ok().with_gain(0.0)));
    assert!(bad(ok().with_max_rows(0)));
    assert!(bad(ok().with_slack(1.0, -1.0)));
    assert!(ok().with_margin(0.01).unwrap().with_max_rows(3).is_ok());
    let arm = ArmState::new(&Q_HOME);
    let mut m = MeshForbiddenRegion::cuboid("nope", c, h, 0.05).unwrap();
    assert!(matches!(
        m.initialize(&arm.state),
        Err(Error::UnknownKinematics(_))
    ));
}

/// Places a box so that the flange origin at q sits at `rel` from the box centre (box frame = base).
fn place(q: &[f64], rel: Vector3<f64>) -> Vector3<f64> {
    flange_p(q) - rel
}

#[test]
fn rows_match_finite_differences_of_triangle_distances() {
    let h = Vector3::new(0.05, 0.04, 0.03);
    let (b, m, gain) = (0.04, 0.005, 0.8);
    // Near a face, near an edge (two faces), near a corner (three faces).
    let rels = [
        Vector3::new(0.01, 0.0, 0.03 + 0.02),
        Vector3::new(0.05 + 0.01, 0.0, 0.03 + 0.015),
        Vector3::new(0.045, 0.035, 0.03 + 0.01),
    ];
    for q in CONFIGS {
        for (k, rel) in rels.iter().enumerate() {
            let c = place(&q, *rel);
            let (v, t) = box_mesh(c, h);
            let mut mesh = MeshForbiddenRegion::new("flange", &v, &t, b)
                .unwrap()
                .with_margin(m)
                .unwrap()
                .with_gain(gain)
                .unwrap();
            let arm = ArmState::new(&q);
            mesh.initialize(&arm.state).unwrap();
            let f = fixture_rows(&mut mesh, &arm.state, Mode::JointIncrement, 0.01).unwrap();
            // Expected: one row per distinct closest point within b (each triangle's distance d_t).
            let p = flange_p(&q);
            let mut expected: Vec<(usize, Vector3<f64>, f64)> = Vec::new();
            for (ti, (c, dt)) in triangle_points(&v, &t, &p).into_iter().enumerate() {
                if dt <= b && !expected.iter().any(|e| (e.1 - c).norm() < 1e-12) {
                    expected.push((ti, c, dt));
                }
            }
            let nf = expected.len();
            assert_eq!(f.a.len(), nf + 6, "config {q:?} case {k}: rows");
            assert!(nf > k, "case {k}: {nf} rows");
            assert_eq!(mesh.size(&arm.state).inequality_rows, f.a.len());
            // The step box: |J_p x| <= (b - m) / sqrt(3) per axis.
            for axis in 0..3 {
                let g = gradient(|q| flange_p(q)[axis], &q, 1e-6);
                for (r, sign) in [(nf + 2 * axis, 1.0), (nf + 2 * axis + 1, -1.0)] {
                    let sg: Vec<f64> = g.iter().map(|x| sign * x).collect();
                    assert_close(&f.a[r], &sg, 1e-7, "step box row");
                    assert!((f.b[r] + (b - m) / 3f64.sqrt()).abs() < 1e-15);
                }
            }
            // Rows are sorted by distance; match each to an unused expected face (ties in any order).
            let mut used = vec![false; expected.len()];
            for i in 0..nf {
                if i > 0 {
                    assert!(f.b[i] <= f.b[i - 1] + 1e-15, "sorted by distance");
                }
                let found = expected.iter().enumerate().position(|(e, &(ti, _, dt))| {
                    if used[e] || (f.b[i] + gain * (dt - m)).abs() > 1e-12 {
                        return false;
                    }
                    let g = gradient(|q| triangle_points(&v, &t, &flange_p(q))[ti].1, &q, 1e-6);
                    f.a[i].iter().zip(&g).all(|(x, y)| (x - y).abs() < 1e-7)
                });
                let e = found
                    .unwrap_or_else(|| panic!("case {k}: row {i} matches no face: {:?}", f.a[i]));
                used[e] = true;
            }
        }
    }
}

#[test]
fn rows_come_and_go_and_are_capped() {
    let q = Q_HOME;
    let h = Vector3::new(0.05, 0.05, 0.05);
    let arm = ArmState::new(&q);
    // Far: the step box only.
    let mut far =
        MeshForbiddenRegion::cuboid("flange", place(&q, Vector3::new(0.0, 0.0, 0.2)), h, 0.05)
            .unwrap();
    far.initialize(&arm.state).unwrap();
    assert_eq!(
        fixture_rows(&mut far, &arm.state, Mode::JointIncrement, 0.01)
            .unwrap()
            .a
            .len(),
        6
    );
    // Inside: one recovery row pushing out of the nearest face (+z, 1 cm deep) at the default rate
    // (0.02 m/s over 0.01 s), the recovery slack, the face's three side rows and the step box.
    let mut inside =
        MeshForbiddenRegion::cuboid("flange", place(&q, Vector3::new(0.0, 0.01, 0.04)), h, 0.05)
            .unwrap()
            .with_margin(0.002)
            .unwrap();
    inside.initialize(&arm.state).unwrap();
    let f = fixture_rows(&mut inside, &arm.state, Mode::JointIncrement, 0.01).unwrap();
    assert_eq!(f.a.len(), 4 + 6);
    assert!((f.b[0] - 0.02 * 0.01).abs() < 1e-15);
    assert_eq!(f.a_slack[0], vec![0.02 * 0.01]);
    assert_eq!(
        (f.slack_costs[0], f.slack_limits[0]),
        (RECOVERY_SLACK_COST, 1.0)
    );
    assert!(
        f.b[1..4].iter().all(|&b| b <= 0.0),
        "side rows hold at x = 0"
    );
    let g = gradient(|qq| flange_p(qq).z, &q, 1e-6);
    assert_close(&f.a[0], &g, 1e-7, "recovery row = +z");
    // Beyond a corner: the three faces' closest points are the same vertex, merged into one row.
    let rel = Vector3::new(0.06, 0.07, 0.08);
    let mut vertex = MeshForbiddenRegion::cuboid("flange", place(&q, rel), h, 0.05).unwrap();
    vertex.initialize(&arm.state).unwrap();
    let f = fixture_rows(&mut vertex, &arm.state, Mode::JointIncrement, 0.01).unwrap();
    assert_eq!(f.a.len(), 1 + 6);
    assert!((f.b[0] + (0.01f64.powi(2) + 0.02f64.powi(2) + 0.03f64.powi(2)).sqrt()).abs() < 1e-12);
    // Above the top face near a corner: the top face and the two side faces (through their edges), or
    // the nearest one when capped.
    let rel = Vector3::new(0.04, 0.04, 0.06);
    let mut corner = MeshForbiddenRegion::cuboid("flange", place(&q, rel), h, 0.05).unwrap();
    corner.initialize(&arm.state).unwrap();
    let f3 = fixture_rows(&mut corner, &arm.state, Mode::JointIncrement, 0.01).unwrap();
    assert!(f3.a.len() >= 3 + 6, "{} rows", f3.a.len());
    let mut capped = MeshForbiddenRegion::cuboid("flange", place(&q, rel), h, 0.05)
        .unwrap()
        .with_max_rows(1)
        .unwrap();
    capped.initialize(&arm.state).unwrap();
    let f1 = fixture_rows(&mut capped, &arm.state, Mode::JointIncrement, 0.01).unwrap();
    assert_eq!(f1.a.len(), 1 + 6);
    // The step box shrinks to the nearest dropped feature (f3's second row, gain 1, margin 0: -d_2).
    assert!(
        (f1.b[1] - f3.b[1] / 3f64.sqrt()).abs() < 1e-12,
        "{} {}",
        f1.b[1],
        f3.b[1]
    );
    assert_eq!(f1.b[0], f3.b[0]);
    assert!(
        (f1.b[0] + 0.01).abs() < 1e-12,
        "the nearest face: {}",
        f1.b[0]
    );
}

#[test]
fn no_motion_is_feasible_beside_an_edge() {
    // Upstream wrote N_i . (p + J x - c_i) >= 0 with the face normal N_i for every face near p: above the
    // top face and near the +x edge, the +x face's row read N_x . (p - c) = -0.04 < 0 and demanded motion
    // in +x. Here every row is satisfied by x = 0 when p is outside by more than the margin.
    let q = Q_HOME;
    let h = Vector3::new(0.1, 0.1, 0.1);
    let arm = ArmState::new(&q);
    let mut mesh =
        MeshForbiddenRegion::cuboid("flange", place(&q, Vector3::new(0.06, 0.0, 0.12)), h, 0.06)
            .unwrap()
            .with_margin(0.005)
            .unwrap();
    mesh.initialize(&arm.state).unwrap();
    let f = fixture_rows(&mut mesh, &arm.state, Mode::JointIncrement, 0.01).unwrap();
    assert!(
        f.a.len() >= 2,
        "the top face and the +x face (through its edge)"
    );
    assert!(f.b.iter().all(|&b| b < 0.0), "rhs {:?}", f.b);
}

#[test]
fn velocity_mode_and_slack() {
    let q = Q_HOME;
    let h = Vector3::new(0.05, 0.05, 0.05);
    let arm = ArmState::new(&q);
    let mut mesh =
        MeshForbiddenRegion::cuboid("flange", place(&q, Vector3::new(0.04, 0.04, 0.06)), h, 0.05)
            .unwrap()
            .with_slack(5.0, 0.003)
            .unwrap();
    mesh.initialize(&arm.state).unwrap();
    let dt = 0.002;
    let inc = fixture_rows(&mut mesh, &arm.state, Mode::JointIncrement, dt).unwrap();
    let vel = fixture_rows(&mut mesh, &arm.state, Mode::JointVelocity, dt).unwrap();
    assert!(inc.a.len() >= 3 + 6);
    for i in 0..inc.a.len() {
        let scaled: Vec<f64> = inc.a[i].iter().map(|x| x * dt).collect();
        assert_close(&vel.a[i], &scaled, 1e-15, "velocity row");
        // The user's slack softens the feature rows, not the step box.
        let soft = if i < inc.a.len() - 6 { 1.0 } else { 0.0 };
        assert_eq!(inc.a_slack[i], vec![soft]);
    }
    assert_eq!(vel.b, inc.b);
    assert_eq!((inc.slack_costs[0], inc.slack_limits[0]), (5.0, 0.003));
}

#[test]
fn state_errors() {
    let mut arm = ArmState::new(&Q_HOME);
    let mut mesh = MeshForbiddenRegion::cuboid(
        "flange",
        Vector3::zeros(),
        Vector3::new(0.1, 0.1, 0.1),
        0.05,
    )
    .unwrap();
    assert!(matches!(
        fixture_rows(&mut mesh, &arm.state, Mode::JointIncrement, 0.01),
        Err(Error::NotInitialized)
    ));
    mesh.initialize(&arm.state).unwrap();
    arm.state
        .kinematics_mut(arm.flange)
        .frame
        .translation
        .vector
        .y = f64::NAN;
    assert_eq!(mesh.size(&arm.state).inequality_rows, 0);
    assert!(matches!(
        fixture_rows(&mut mesh, &arm.state, Mode::JointIncrement, 0.01),
        Err(Error::NonFinite { .. })
    ));
}

fn tool_offset() -> Isometry3<f64> {
    Isometry3::translation(0.0, 0.0, 0.1)
}

fn box_loop(mode: Mode, steps: usize, start_inside: bool) -> (f64, f64, Vec<f64>, Vec<Vec<f64>>) {
    let (mut arm, tool) = arm_with_tool(&Q_HOME, tool_offset());
    let p0 = arm.state.kinematics(tool).position();
    let h = Vector3::new(0.03, 0.03, 0.03);
    let m = 0.005;
    // A box between the tool point and its target (or around the point, to test recovery).
    let c = if start_inside {
        p0 + Vector3::new(0.02, 0.0, 0.0)
    } else {
        p0 + Vector3::new(0.07, 0.004, 0.002)
    };
    let mut mesh = MeshForbiddenRegion::cuboid("tool", c, h, 0.03)
        .unwrap()
        .with_margin(m)
        .unwrap()
        .with_gain(0.4)
        .unwrap();
    let probe = mesh.clone();
    // The straight path to the target crosses the box: the point must slide along it.
    let target = p0 + Vector3::new(0.14, 0.05, 0.0);
    let mut track = Track::new("tool", target, 0.002);
    let mut min_sd = f64::INFINITY;
    let mut xs = Vec::new();
    simulate(
        &mut arm,
        &mut [&mut mesh, &mut track],
        steps,
        mode,
        0.01,
        |arm, step, z| {
            let sd = probe.signed_distance(&arm.state.kinematics(tool).position());
            // From inside: out at the recovery rate (0.02 m/s, 0.2 mm per cycle) from 1.5 cm deep.
            if !start_inside || step > 120 {
                min_sd = min_sd.min(sd);
                assert!(sd >= m - 1e-4, "step {step}: signed distance {sd}");
            }
            xs.push(z[..7].to_vec());
        },
    );
    let end = (arm.state.kinematics(tool).position() - target).norm();
    (min_sd, end, arm.q(), xs)
}

#[test]
fn closed_loop_point_never_enters_the_box() {
    let (min_sd, end, _, _) = box_loop(Mode::JointIncrement, 1000, false);
    assert!(min_sd < 0.005 + 2e-3, "the box was reached: {min_sd}");
    // It slid around the box to the target behind it.
    assert!(end < 0.01, "distance to target {end}");
}

#[test]
fn closed_loop_recovers_from_inside() {
    let (min_sd, _, _, _) = box_loop(Mode::JointIncrement, 300, true);
    assert!(min_sd >= 0.005 - 1e-4);
}

#[test]
fn joint_velocity_mode_gives_the_same_motion() {
    let (_, _, q_inc, x_inc) = box_loop(Mode::JointIncrement, 60, false);
    let (_, _, q_vel, x_vel) = box_loop(Mode::JointVelocity, 60, false);
    let tol = support::closed_loop::agreement();
    assert_close(&q_inc, &q_vel, tol, "final q");
    for (xi, xv) in x_inc.iter().zip(&x_vel) {
        let scaled: Vec<f64> = xv.iter().map(|v| v * 0.01).collect();
        assert_close(xi, &scaled, tol, "x_vel dt = x_inc");
    }
}

#[test]
fn closed_loop_slack_yields_by_at_most_its_limit() {
    let (mut arm, tool) = arm_with_tool(&Q_HOME, tool_offset());
    let p0 = arm.state.kinematics(tool).position();
    let (m, limit) = (0.004, 0.003);
    let c = p0 + Vector3::new(0.05, 0.0, 0.0);
    let h = Vector3::new(0.03, 0.03, 0.03);
    // A cheap slack: the target at the box centre pulls the point in; the region yields up to `limit`.
    let mut mesh = MeshForbiddenRegion::cuboid("tool", c, h, 0.02)
        .unwrap()
        .with_margin(m)
        .unwrap()
        .with_gain(0.5)
        .unwrap()
        .with_slack(0.5, limit)
        .unwrap();
    let probe = mesh.clone();
    let mut track = Track::new("tool", c, 0.002);
    let mut min_sd = f64::INFINITY;
    simulate(
        &mut arm,
        &mut [&mut mesh, &mut track],
        400,
        Mode::JointIncrement,
        0.01,
        |arm, step, z| {
            let sd = probe.signed_distance(&arm.state.kinematics(tool).position());
            min_sd = min_sd.min(sd);
            assert!(z[7] >= -1e-12 && z[7] <= limit + 1e-12, "slack {}", z[7]);
            assert!(sd >= m - limit - 1e-4, "step {step}: signed distance {sd}");
        },
    );
    assert!(min_sd < m - 0.5 * limit, "it yielded: {min_sd}");
}
