//! Bad URDFs and bad inputs are errors naming the joint or link, never a panic.

mod common;

use nalgebra::{Matrix6xX, Point3};
use robot_model::{Error, LinkId, Model, panda};

const LIMIT: &str = r#"<limit lower="-1" upper="1" velocity="1" effort="1"/>"#;

/// A URDF of links `links` and joints given as (name, type, parent, child, extra XML).
fn urdf(links: &[&str], joints: &[(&str, &str, &str, &str, &str)]) -> String {
    let mut s = String::from(r#"<robot name="bad">"#);
    for l in links {
        s += &format!(r#"<link name="{l}"/>"#);
    }
    for (name, kind, parent, child, extra) in joints {
        s += &format!(
            r#"<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>{extra}</joint>"#
        );
    }
    s + "</robot>"
}

fn load_err(text: &str) -> Error {
    match Model::from_urdf_str(text) {
        Ok(_) => panic!("loaded a bad URDF: {text}"),
        Err(e) => e,
    }
}

fn revolute(extra: &str) -> String {
    format!(r#"<axis xyz="0 0 1"/>{LIMIT}{extra}"#)
}

#[test]
fn a_cycle_names_a_link_on_it() {
    let r = revolute("");
    // a -> b -> c -> b: b has one parent each time, but b and c hang off no root.
    let e = load_err(&urdf(
        &["a", "b", "c"],
        &[
            ("j1", "revolute", "b", "c", &r),
            ("j2", "revolute", "c", "b", &r),
        ],
    ));
    assert!(
        matches!(&e, Error::Cycle { link } if link == "b" || link == "c"),
        "{e}"
    );
    // Every link a child: no root at all.
    let e = load_err(&urdf(
        &["a", "b"],
        &[
            ("j1", "revolute", "a", "b", &r),
            ("j2", "revolute", "b", "a", &r),
        ],
    ));
    assert!(matches!(&e, Error::Cycle { .. }), "{e}");
    assert!(e.to_string().contains("cycle"));
}

#[test]
fn unknown_links_and_joints_are_named() {
    let r = revolute("");
    let e = load_err(&urdf(&["a", "b"], &[("j1", "revolute", "a", "nope", &r)]));
    assert!(
        matches!(&e, Error::Joint { joint, message } if joint == "j1" && message.contains("nope")),
        "{e}"
    );
    let e = load_err(&urdf(&["a", "b"], &[("j1", "revolute", "ghost", "b", &r)]));
    assert!(
        e.to_string().contains("ghost") && e.to_string().contains("j1"),
        "{e}"
    );
    let mimic = revolute(r#"<mimic joint="phantom"/>"#);
    let e = load_err(&urdf(
        &["a", "b", "c"],
        &[
            ("j1", "revolute", "a", "b", &r),
            ("j2", "revolute", "b", "c", &mimic),
        ],
    ));
    assert!(
        matches!(&e, Error::Joint { joint, message } if joint == "j2" && message.contains("phantom")),
        "{e}"
    );
    let model = panda::model();
    assert!(matches!(model.link_id("nope"), Err(Error::UnknownLink(l)) if l == "nope"));
    assert!(matches!(model.joint_index("nope"), Err(Error::UnknownJoint(j)) if j == "nope"));
}

#[test]
fn non_finite_numbers_are_named() {
    let r = revolute("");
    let nan_origin = format!(r#"<origin xyz="0 NaN 0"/>{r}"#);
    let e = load_err(&urdf(
        &["a", "b"],
        &[("j1", "revolute", "a", "b", &nan_origin)],
    ));
    assert!(
        matches!(&e, Error::Joint { joint, message } if joint == "j1" && message.contains("origin")),
        "{e}"
    );
    let inf_rpy = format!(r#"<origin rpy="0 inf 0"/>{r}"#);
    let e = load_err(&urdf(&["a", "b"], &[("j1", "fixed", "a", "b", &inf_rpy)]));
    assert!(
        matches!(&e, Error::Joint { joint, .. } if joint == "j1"),
        "{e}"
    );
    let zero_axis = format!(r#"<axis xyz="0 0 0"/>{LIMIT}"#);
    let e = load_err(&urdf(
        &["a", "b"],
        &[("j1", "prismatic", "a", "b", &zero_axis)],
    ));
    assert!(
        matches!(&e, Error::Joint { joint, message } if joint == "j1" && message.contains("axis")),
        "{e}"
    );
    let nan_axis = format!(r#"<axis xyz="0 nan 1"/>{LIMIT}"#);
    let e = load_err(&urdf(
        &["a", "b"],
        &[("j1", "revolute", "a", "b", &nan_axis)],
    ));
    assert!(
        matches!(&e, Error::Joint { joint, .. } if joint == "j1"),
        "{e}"
    );
    let nan_limit = r#"<axis xyz="0 0 1"/><limit lower="NaN" upper="1" velocity="1" effort="1"/>"#;
    let e = load_err(&urdf(
        &["a", "b"],
        &[("j1", "revolute", "a", "b", nan_limit)],
    ));
    assert!(
        matches!(&e, Error::Joint { joint, message } if joint == "j1" && message.contains("limits")),
        "{e}"
    );
    let nan_mimic = revolute(r#"<mimic joint="j1" multiplier="nan"/>"#);
    let e = load_err(&urdf(
        &["a", "b", "c"],
        &[
            ("j1", "revolute", "a", "b", &r),
            ("j2", "revolute", "b", "c", &nan_mimic),
        ],
    ));
    assert!(
        matches!(&e, Error::Joint { joint, .. } if joint == "j2"),
        "{e}"
    );
    let collision = r#"<robot name="bad"><link name="a"><collision><origin xyz="nan 0 0"/>
        <geometry><sphere radius="0.1"/></geometry></collision></link></robot>"#;
    let e = load_err(collision);
    assert!(
        matches!(&e, Error::Link { link, message } if link == "a" && message.contains("collision 0")),
        "{e}"
    );
    let radius = r#"<robot name="bad"><link name="a"><collision><geometry><sphere radius="-1"/></geometry>
        </collision></link></robot>"#;
    assert!(matches!(load_err(radius), Error::Link { link, .. } if link == "a"));
}

#[test]
fn structural_defects_are_named() {
    let r = revolute("");
    let bad_limits = r#"<axis xyz="0 0 1"/><limit lower="1" upper="-1" velocity="1" effort="1"/>"#;
    let e = load_err(&urdf(
        &["a", "b"],
        &[("j1", "revolute", "a", "b", bad_limits)],
    ));
    assert!(
        matches!(&e, Error::Joint { joint, .. } if joint == "j1"),
        "{e}"
    );
    let e = load_err(&urdf(&["a", "b", "c"], &[("j1", "revolute", "a", "b", &r)]));
    assert!(
        matches!(&e, Error::Link { link, message } if link == "c" && message.contains("\"a\"")),
        "{e}"
    );
    let e = load_err(&urdf(
        &["a", "b", "c"],
        &[
            ("j1", "revolute", "a", "c", &r),
            ("j2", "revolute", "b", "c", &r),
        ],
    ));
    assert!(
        matches!(&e, Error::Link { link, message } if link == "c" && message.contains("j2")),
        "{e}"
    );
    let e = load_err(&urdf(&["a", "a"], &[]));
    assert!(matches!(&e, Error::Link { link, .. } if link == "a"), "{e}");
    let e = load_err(&urdf(
        &["a", "b", "c"],
        &[
            ("j1", "revolute", "a", "b", &r),
            ("j1", "revolute", "b", "c", &r),
        ],
    ));
    assert!(
        matches!(&e, Error::Joint { joint, .. } if joint == "j1"),
        "{e}"
    );
    let e = load_err(&urdf(&["a", "b"], &[("free", "floating", "a", "b", "")]));
    assert!(
        matches!(&e, Error::Joint { joint, .. } if joint == "free"),
        "{e}"
    );
    let to_fixed = revolute(r#"<mimic joint="j1"/>"#);
    let e = load_err(&urdf(
        &["a", "b", "c"],
        &[
            ("j1", "fixed", "a", "b", ""),
            ("j2", "revolute", "b", "c", &to_fixed),
        ],
    ));
    assert!(
        matches!(&e, Error::Joint { joint, message } if joint == "j2" && message.contains("fixed")),
        "{e}"
    );
    let (m1, m2) = (
        revolute(r#"<mimic joint="j2"/>"#),
        revolute(r#"<mimic joint="j1"/>"#),
    );
    let e = load_err(&urdf(
        &["a", "b", "c"],
        &[
            ("j1", "revolute", "a", "b", &m1),
            ("j2", "revolute", "b", "c", &m2),
        ],
    ));
    assert!(
        matches!(&e, Error::Joint { message, .. } if message.contains("cycle")),
        "{e}"
    );
    assert!(matches!(load_err("<robot"), Error::Urdf(_)));
    assert!(matches!(
        load_err(r#"<robot name="empty"></robot>"#),
        Error::Urdf(_)
    ));
    assert!(matches!(
        Model::from_urdf_file("/nonexistent/robot.urdf"),
        Err(Error::Io { .. })
    ));
}

#[test]
fn bad_inputs_at_run_time_are_errors() {
    let m = panda::model();
    let mut poses = m.link_poses();
    let mut jac = Matrix6xX::zeros(7);
    assert!(matches!(
        m.forward_kinematics(&[0.0; 6], &mut poses),
        Err(Error::JointCount {
            expected: 7,
            found: 6,
            ..
        })
    ));
    let mut q = [0.0; 7];
    q[3] = f64::NAN;
    let e = m.forward_kinematics(&q, &mut poses).unwrap_err();
    assert!(
        matches!(&e, Error::NonFinite { joint, index: 3, .. } if joint == "panda_joint4"),
        "{e}"
    );
    assert!(m.link_pose(&q, LinkId::from_index(2)).is_err());
    q[3] = -1.0;
    assert!(matches!(
        m.forward_kinematics(&q, &mut poses[..5]),
        Err(Error::Storage { .. })
    ));
    m.forward_kinematics(&q, &mut poses).unwrap();
    let link = m.link_id("panda_link5").unwrap();
    let mut wrong = Matrix6xX::zeros(6);
    assert!(matches!(
        m.link_jacobian(&poses, link, &mut wrong),
        Err(Error::Storage {
            expected: 7,
            found: 6,
            ..
        })
    ));
    assert!(matches!(
        m.point_jacobian(&poses, link, &Point3::new(f64::NAN, 0.0, 0.0), &mut jac),
        Err(Error::NonFinitePoint(_))
    ));
    assert!(matches!(
        m.link_jacobian(&poses, LinkId::from_index(99), &mut jac),
        Err(Error::Storage { .. })
    ));
    assert!(m.link_pose(&q, LinkId::from_index(99)).is_err());
}
