//! The `<collision>` elements read into per-link shapes with their origins.

mod common;

use common::torso;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use robot_model::{Shape, panda};

#[test]
fn every_shape_kind_and_origin_is_read() {
    let m = torso();
    let link = |name: &str| m.link(m.link_id(name).unwrap());
    let base = &link("base_link").collision;
    assert_eq!(base.len(), 1);
    assert_eq!(base[0].name.as_deref(), Some("base_box"));
    assert_eq!(
        base[0].shape,
        Shape::Box {
            size: Vector3::new(0.6, 0.5, 0.2)
        }
    );
    assert_eq!(
        base[0].shape.half_extents(),
        Some(Vector3::new(0.3, 0.25, 0.1))
    );
    assert_eq!(base[0].origin, Isometry3::translation(0.0, 0.0, 0.1));
    assert_eq!(
        link("torso").collision[0].shape,
        Shape::Cylinder {
            radius: 0.15,
            length: 0.5
        }
    );
    assert_eq!(
        link("head").collision[0].shape,
        Shape::Sphere { radius: 0.12 }
    );
    assert_eq!(link("head").collision[0].origin, Isometry3::identity());
    let capsule = &link("l_upper").collision[0];
    assert_eq!(
        capsule.shape,
        Shape::Capsule {
            radius: 0.05,
            length: 0.3
        }
    );
    let expect = Isometry3::from_parts(
        Translation3::new(0.15, 0.0, 0.0),
        UnitQuaternion::from_euler_angles(0.0, std::f64::consts::FRAC_PI_2, 0.0),
    );
    assert!(capsule.origin.rotation.angle_to(&expect.rotation) < 1e-15);
    // The capsule's axis (its z) lies along the link's x.
    assert!((capsule.origin.rotation * Vector3::z() - Vector3::x()).norm() < 1e-15);
    let mesh = &link("l_hand").collision[0];
    assert_eq!(
        mesh.shape,
        Shape::Mesh {
            filename: "package://test/meshes/hand.stl".into(),
            scale: Vector3::new(0.001, 0.001, 0.002),
        }
    );
    assert_eq!(mesh.shape.half_extents(), None);
    let fore = &link("r_fore").collision;
    let names: Vec<_> = fore.iter().map(|c| c.name.as_deref()).collect();
    assert_eq!(names, [Some("r_fore_shaft"), Some("r_fore_ball")]);
    assert!(link("l_mount").collision.is_empty());
    // The shipped Panda is kinematics only.
    assert!(
        panda::model()
            .links()
            .iter()
            .all(|l| l.collision.is_empty())
    );
}
