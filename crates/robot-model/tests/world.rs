//! Two arms in one world: each robot's links at its base transform, joint vectors concatenated, Jacobians
//! with zero columns for the other robot's joints.

mod common;

use common::Rng;
use nalgebra::{Isometry3, Matrix6xX, Translation3, UnitQuaternion};
use robot_model::{Error, World, panda};

fn bases() -> (Isometry3<f64>, Isometry3<f64>) {
    (
        Isometry3::from_parts(
            Translation3::new(0.0, 0.4, 0.0),
            UnitQuaternion::from_euler_angles(0.0, 0.0, -0.5),
        ),
        Isometry3::from_parts(
            Translation3::new(0.2, -0.4, 0.05),
            UnitQuaternion::from_euler_angles(0.2, 0.0, 0.5),
        ),
    )
}

#[test]
fn two_arms_are_each_arm_at_its_base() {
    let arm = panda::model();
    let (left, right) = bases();
    let world = World::new()
        .add("left", &arm, left)
        .unwrap()
        .add("right", &arm, right)
        .unwrap()
        .build();
    assert_eq!(world.dof(), 14);
    assert_eq!(world.num_links(), 18);
    assert_eq!(world.joints()[7].name, "right/panda_joint1");
    assert_eq!(world.joint_index("left/panda_joint7").unwrap(), 6);
    let robots = world.robots();
    assert_eq!(robots.len(), 2);
    assert_eq!(
        (robots[1].name.as_str(), robots[1].joints.clone()),
        ("right", 7..14)
    );
    assert_eq!(robots[1].links, 9..18);
    assert_eq!(robots[1].base, right);

    let mut rng = Rng(3);
    let (mut wp, mut ap) = (world.link_poses(), arm.link_poses());
    let (mut wj, mut aj) = (Matrix6xX::zeros(14), Matrix6xX::zeros(7));
    for _ in 0..20 {
        let ql = rng.config(&arm);
        let qr = rng.config(&arm);
        let q: Vec<f64> = ql.iter().chain(&qr).copied().collect();
        world.forward_kinematics(&q, &mut wp).unwrap();
        for (name, base, qa, cols) in [("left", left, &ql, 0..7), ("right", right, &qr, 7..14)] {
            arm.forward_kinematics(qa, &mut ap).unwrap();
            for (i, link) in arm.links().iter().enumerate() {
                let id = world.link_id(&format!("{name}/{}", link.name)).unwrap();
                let expect = base * ap[i];
                assert!(
                    (wp[id.index()].translation.vector - expect.translation.vector).norm() < 1e-12
                );
                assert!(wp[id.index()].rotation.angle_to(&expect.rotation) < 1e-12);
                world.link_jacobian(&wp, id, &mut wj).unwrap();
                arm.link_jacobian(&ap, robot_model::LinkId::from_index(i), &mut aj)
                    .unwrap();
                for c in 0..14 {
                    for r in (0..6).step_by(3) {
                        let w = wj.fixed_view::<3, 1>(r, c).into_owned();
                        let expect = if cols.contains(&c) {
                            // The single arm's column, rotated into the world frame.
                            base.rotation * aj.fixed_view::<3, 1>(r, c - cols.start).into_owned()
                        } else {
                            nalgebra::Vector3::zeros()
                        };
                        assert!(
                            (w - expect).norm() < 1e-12,
                            "{name} {}: column {c}",
                            link.name
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn robot_names_are_checked() {
    let arm = panda::model();
    let w = World::new().add("a", &arm, Isometry3::identity()).unwrap();
    assert!(matches!(
        w.clone().add("a", &arm, Isometry3::identity()),
        Err(Error::Robot { robot, .. }) if robot == "a"
    ));
    assert!(matches!(
        w.clone().add("x/y", &arm, Isometry3::identity()),
        Err(Error::Robot { .. })
    ));
    assert!(matches!(
        w.clone().add("", &arm, Isometry3::identity()),
        Err(Error::Robot { .. })
    ));
    let nan = Isometry3::translation(f64::NAN, 0.0, 0.0);
    assert!(matches!(w.add("b", &arm, nan), Err(Error::Robot { robot, .. }) if robot == "b"));
}

#[test]
fn a_world_of_worlds_keeps_every_base() {
    let arm = panda::model();
    let (left, right) = bases();
    let pair = World::new()
        .add("l", &arm, left)
        .unwrap()
        .add("r", &arm, right)
        .unwrap()
        .build();
    let shift = Isometry3::translation(1.0, 2.0, 0.5);
    let outer = World::new().add("cell", &pair, shift).unwrap().build();
    assert_eq!(outer.robots().len(), 2);
    assert_eq!(outer.robots()[1].name, "cell/r");
    let q = vec![0.3; 14];
    let (mut a, mut b) = (pair.link_poses(), outer.link_poses());
    pair.forward_kinematics(&q, &mut a).unwrap();
    outer.forward_kinematics(&q, &mut b).unwrap();
    let i = outer.link_id("cell/r/panda_link8").unwrap().index();
    let j = pair.link_id("r/panda_link8").unwrap().index();
    assert!(((shift * a[j]).translation.vector - b[i].translation.vector).norm() < 1e-12);
}
