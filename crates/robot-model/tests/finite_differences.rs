//! Point Jacobians on every link against finite differences of the forward kinematics: the Panda, the
//! torso tree, a world of two Pandas and the torso, and a mimic of a mimic.

mod common;

use common::{Rng, torso};
use nalgebra::{Isometry3, Matrix6xX, Point3, Translation3, UnitQuaternion, Vector3};
use robot_model::{LinkId, Model, World, panda};

/// A 4th-order central difference of `f` at `q` along joint `j` (error O(h^4), so close to round-off).
fn derivative(
    model: &Model,
    q: &[f64],
    j: usize,
    link: LinkId,
    local: &Point3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    let h = 1e-3;
    let at = |t: f64| {
        let mut qt = q.to_vec();
        qt[j] += t;
        model.link_pose(&qt, link).unwrap()
    };
    let (p2, p1, m1, m2) = (at(2.0 * h), at(h), at(-h), at(-2.0 * h));
    let v = ((p1 * local - m1 * local) * 8.0 - (p2 * local - m2 * local)) / (12.0 * h);
    // Angular velocity: rotation vectors of R(q+t) R(q)^T, differenced the same way.
    let r0 = at(0.0).rotation;
    let w_of = |t: &Isometry3<f64>| (t.rotation * r0.inverse()).scaled_axis();
    let w = ((w_of(&p1) - w_of(&m1)) * 8.0 - (w_of(&p2) - w_of(&m2))) / (12.0 * h);
    (v, w)
}

fn check(model: &Model, seed: u64, samples: usize) -> f64 {
    let mut rng = Rng(seed);
    let mut poses = model.link_poses();
    let mut jac = Matrix6xX::zeros(model.dof());
    let mut tip_jac = Matrix6xX::<f64>::zeros(model.dof());
    let mut frame = Isometry3::<f64>::identity();
    let mut worst: f64 = 0.0;
    for _ in 0..samples {
        let q = rng.config(model);
        model.forward_kinematics(&q, &mut poses).unwrap();
        for i in 0..model.num_links() {
            let link = LinkId::from_index(i);
            // The single-link evaluation agrees with the whole tree's.
            let t = model.link_pose(&q, link).unwrap();
            assert!((t.translation.vector - poses[i].translation.vector).norm() < 1e-13);
            assert!(t.rotation.angle_to(&poses[i].rotation) < 1e-13);
            let local = Point3::new(
                rng.range(-0.2, 0.2),
                rng.range(-0.2, 0.2),
                rng.range(-0.2, 0.2),
            );
            let world = poses[i] * local;
            model
                .point_jacobian(&poses, link, &world, &mut jac)
                .unwrap();
            // The buffer-free evaluation of a tip frame on the link agrees with the buffer's.
            let tip = Isometry3::from_parts(
                Translation3::from(local.coords),
                UnitQuaternion::from_euler_angles(0.1, 0.2, 0.3),
            );
            model
                .frame_jacobian(&q, link, &tip, &mut frame, &mut tip_jac)
                .unwrap();
            assert!((frame.translation.vector - world.coords).norm() < 1e-12);
            assert!(frame.rotation.angle_to(&(poses[i].rotation * tip.rotation)) < 1e-12);
            let gap = (&tip_jac - &jac).amax();
            assert!(
                gap < 1e-12,
                "{}: frame_jacobian differs by {gap:e}",
                model.name()
            );
            for j in 0..model.dof() {
                let (v, w) = derivative(model, &q, j, link, &local);
                for k in 0..3 {
                    worst = worst
                        .max((jac[(k, j)] - v[k]).abs())
                        .max((jac[(3 + k, j)] - w[k]).abs());
                }
            }
        }
    }
    eprintln!(
        "{}: worst |J - finite difference| = {worst:e}",
        model.name()
    );
    worst
}

/// What a 4th-order difference with h = 1e-3 resolves: its truncation error is O(h^4) and its round-off
/// about 1e-16 / h times the poses' scale, so it cannot check the analytic Jacobians to 1e-12 everywhere
/// (the oracle test against `k` does).
const FD_TOLERANCE: f64 = 1e-10;

#[test]
fn panda_point_jacobians_match_finite_differences() {
    let worst = check(&panda::model(), 12345, 10);
    assert!(worst < FD_TOLERANCE, "worst difference {worst:e}");
}

#[test]
fn torso_point_jacobians_match_finite_differences() {
    let worst = check(&torso(), 999, 10);
    assert!(worst < FD_TOLERANCE, "worst difference {worst:e}");
}

#[test]
fn world_point_jacobians_match_finite_differences() {
    let arm = panda::model();
    let base = |x: f64, y: f64, yaw: f64| {
        Isometry3::from_parts(
            Translation3::new(x, y, 0.1),
            UnitQuaternion::from_euler_angles(0.1, -0.05, yaw),
        )
    };
    let world = World::new()
        .add("left", &arm, base(0.0, 0.4, 0.3))
        .unwrap()
        .add("right", &arm, base(0.1, -0.4, -2.0))
        .unwrap()
        .add("torso", &torso(), base(1.0, 0.0, 3.0))
        .unwrap()
        .build();
    assert_eq!(world.dof(), 7 + 7 + 9);
    let worst = check(&world, 4242, 3);
    assert!(worst < FD_TOLERANCE, "worst difference {worst:e}");
}

#[test]
fn a_mimic_of_a_mimic_composes_and_folds_into_the_master() {
    // b follows a (q_b = 2 q_a + 0.1), c follows b (q_c = -0.5 q_b + 0.3), all on one path.
    let urdf = r#"<robot name="chain">
      <link name="l0"/><link name="l1"/><link name="l2"/><link name="l3"/>
      <joint name="a" type="revolute"><origin xyz="0 0 0.2"/><parent link="l0"/><child link="l1"/>
        <axis xyz="0 0 1"/><limit lower="-1" upper="1" velocity="1" effort="1"/></joint>
      <joint name="b" type="revolute"><origin xyz="0.3 0 0" rpy="0.4 0 0"/><parent link="l1"/>
        <child link="l2"/><axis xyz="0 1 0"/><limit lower="-9" upper="9" velocity="1" effort="1"/>
        <mimic joint="a" multiplier="2" offset="0.1"/></joint>
      <joint name="c" type="prismatic"><origin xyz="0.2 0 0"/><parent link="l2"/><child link="l3"/>
        <axis xyz="1 0 0"/><limit lower="-9" upper="9" velocity="1" effort="1"/>
        <mimic joint="b" multiplier="-0.5" offset="0.3"/></joint>
    </robot>"#;
    let model = Model::from_urdf_str(urdf).unwrap();
    assert_eq!(model.dof(), 1);
    let c = model.mimic_joints().iter().find(|m| m.name == "c").unwrap();
    assert_eq!((c.master, c.multiplier, c.offset), (0, -1.0, -0.05 + 0.3));
    // At q_a = 0.2: q_b = 0.5, q_c = 0.05; l3 = l2 * (0.2 + 0.05, 0, 0).
    let q = [0.2];
    let l2 = model.link_pose(&q, model.link_id("l2").unwrap()).unwrap();
    let l3 = model.link_pose(&q, model.link_id("l3").unwrap()).unwrap();
    let expect = l2 * Point3::new(0.25, 0.0, 0.0);
    assert!((l3.translation.vector - expect.coords).norm() < 1e-15);
    let worst = check(&model, 5, 10);
    assert!(worst < FD_TOLERANCE, "worst difference {worst:e}");
}
