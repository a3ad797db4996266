//! The URDF's limits read into the model and into the limit fixtures: checked through the rows the fixtures
//! write into a controller's tableau.

mod common;

use common::torso;
use robot_model::{Error, JointKind, Model, panda};
use saw_controllers::{Controller, JointState, Mode, State};

#[test]
fn panda_limits_are_the_published_ones() {
    let m = panda::model();
    let j = m.joints();
    assert_eq!(j[3].name, "panda_joint4");
    assert_eq!((j[3].lower, j[3].upper), (-3.0718, -0.0698));
    assert_eq!(j[5].upper, 3.7525);
    assert_eq!(j[6].velocity, 2.61);
    assert_eq!(j[0].effort, 87.0);
    assert!(j.iter().all(|j| j.kind == JointKind::Revolute));
}

#[test]
fn torso_limits_kinds_and_mimics() {
    let m = torso();
    let names: Vec<&str> = m.joints().iter().map(|j| j.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "torso_lift",
            "head_pan",
            "l_shoulder",
            "l_elbow",
            "l_wrist",
            "l_finger_a_joint",
            "r_shoulder",
            "r_elbow",
            "r_jaw"
        ]
    );
    let lift = &m.joints()[0];
    assert_eq!(
        (lift.kind, lift.lower, lift.upper, lift.velocity),
        (JointKind::Prismatic, 0.0, 0.4, 0.1)
    );
    let head = &m.joints()[1];
    assert_eq!(head.kind, JointKind::Continuous);
    assert_eq!(
        (head.lower, head.upper, head.velocity),
        (f64::NEG_INFINITY, f64::INFINITY, 1.5)
    );
    let mimics: Vec<_> = m
        .mimic_joints()
        .iter()
        .map(|x| (x.name.as_str(), x.master, x.multiplier, x.offset))
        .collect();
    assert_eq!(
        mimics,
        [
            ("l_finger_b_joint", 5, -1.0, 0.0),
            ("r_jaw_follower", 8, 0.5, 0.1)
        ]
    );
}

/// The controller's inequality rows after one cycle at q (JointIncrement, so x is the increment): each row
/// as (its non-zero column, coefficient, right-hand side).
fn rows(m: &Model, q: &[f64], dt: f64) -> Vec<(usize, f64, f64)> {
    let n = m.dof();
    let mut state = State::new();
    state.add_joint_state(JointState::new("q", n)).unwrap();
    let mut c = Controller::new(n, Mode::JointIncrement, state);
    let js = c.state().joint_state_id("q").unwrap();
    c.state_mut().joint_state_mut(js).set_positions(q);
    c.add("position", m.joint_limits("q").unwrap()).unwrap();
    c.add("velocity", m.joint_velocity_limits("q").unwrap())
        .unwrap();
    c.step(dt);
    let p = c.to_problem().unwrap();
    (0..p.a.nrows())
        .map(|r| {
            let cols: Vec<usize> = (0..n).filter(|&j| p.a[(r, j)] != 0.0).collect();
            assert_eq!(cols.len(), 1, "row {r} touches one joint");
            (cols[0], p.a[(r, cols[0])], p.b[r])
        })
        .collect()
}

#[test]
fn the_fixtures_hold_the_urdf_limits() {
    for m in [panda::model(), torso()] {
        let q: Vec<f64> = m
            .joints()
            .iter()
            .map(|j| {
                if j.lower.is_finite() {
                    0.3 * j.lower + 0.7 * j.upper
                } else {
                    0.5
                }
            })
            .collect();
        let dt = 0.01;
        let got = rows(&m, &q, dt);
        let mut expect = Vec::new();
        for (i, j) in m.joints().iter().enumerate() {
            if j.kind != JointKind::Continuous {
                // lower <= q + x <= upper.
                expect.push((i, 1.0, j.lower - q[i]));
                expect.push((i, -1.0, q[i] - j.upper));
            }
        }
        for (i, j) in m.joints().iter().enumerate() {
            // |x| <= velocity dt.
            expect.push((i, 1.0, -j.velocity * dt));
            expect.push((i, -1.0, -j.velocity * dt));
        }
        assert_eq!(got.len(), expect.len(), "{}", m.name());
        for (g, e) in got.iter().zip(&expect) {
            assert_eq!((g.0, g.1), (e.0, e.1), "{}", m.name());
            assert!((g.2 - e.2).abs() < 1e-12, "{}: {g:?} vs {e:?}", m.name());
        }
    }
}

#[test]
fn missing_limits_are_errors_naming_the_joint() {
    let urdf = r#"<robot name="r"><link name="a"/><link name="b"/><link name="c"/>
      <joint name="spin" type="continuous"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/></joint>
      <joint name="slide" type="prismatic"><parent link="b"/><child link="c"/><axis xyz="1 0 0"/>
        <limit lower="0" upper="1" velocity="0.5" effort="1"/></joint></robot>"#;
    let m = Model::from_urdf_str(urdf).unwrap();
    // The continuous joint has no velocity limit: named.
    let e = m.joint_velocity_limits("q").unwrap_err();
    assert!(
        matches!(&e, Error::Joint { joint, .. } if joint == "spin"),
        "{e}"
    );
    // Position limits on the prismatic joint only.
    assert_eq!(m.joint_limits("q").unwrap().joints(), &[1]);
    let spin_only = r#"<robot name="r"><link name="a"/><link name="b"/>
      <joint name="spin" type="continuous"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>
      <limit velocity="1" effort="1"/></joint></robot>"#;
    let m = Model::from_urdf_str(spin_only).unwrap();
    assert!(matches!(m.joint_limits("q"), Err(Error::Robot { .. })));
    assert!(m.joint_velocity_limits("q").is_ok());
}
