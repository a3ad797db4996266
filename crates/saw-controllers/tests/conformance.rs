//! Every library fixture through the conformance checks of `support::conformance`: its parameters are
//! validated, velocity mode equals increment mode, its rows match finite differences of its gap or error,
//! and a NaN in each state object it reads fails its cycle naming it. The list is complete: it is compared
//! against the fixtures `fixtures/mod.rs` re-exports.
mod support;

use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};
use saw_controllers::fixtures::{
    CartesianLimits, CartesianRows, CartesianVelocity, Cone, Cylinder, Damping, FixOrientation,
    Follow, JointAccelerationLimits, JointLimits, JointPosition, JointVelocity,
    JointVelocityLimits, MeshForbiddenRegion, Plane, Polytope, Rcm, SensorCompliance, Sphere,
    StayOnAxis,
};

use support::arm::Q_HOME;
use support::conformance::{
    ARM, FLANGE, FLANGE_AND_SENSOR, FLANGE_AND_TARGET, Quantity, error, error_within,
    fixture_conformance, gap, gap_of_row_sum, gap_of_rows, reexported_fixtures,
};

/// The gain every fixture that has one is given (the finite-difference check divides by it).
const K: f64 = 0.5;

/// No cap: the finite-difference check needs the uncapped error.
const INF: f64 = f64::INFINITY;

/// `v` shifted by `by` on every entry.
fn shifted(v: [f64; 7], by: f64) -> [f64; 7] {
    v.map(|x| x + by)
}

fixture_conformance! {
    // Guidance.
    cartesian_velocity: CartesianVelocity {
        build: |_| {
            let mut f = CartesianVelocity::new("flange", CartesianRows::Full);
            f.set_twist(Vector3::new(0.01, 0.0, -0.02), Vector3::new(0.0, 0.1, 0.0))
                .unwrap();
            f
        },
        invalid: {
            "weight" => CartesianVelocity::new("flange", CartesianRows::Full).with_weight(-1.0),
            "linear velocity" => CartesianVelocity::new("flange", CartesianRows::Full)
                .set_twist(Vector3::new(f64::NAN, 0.0, 0.0), Vector3::zeros()),
        },
        rows: Quantity::None("the commanded twist is a constant"),
        reads: FLANGE,
    }
    damping: Damping {
        build: |_| {
            Damping::for_joint_state("arm", 0.1).unwrap()
        },
        invalid: {
            "weight" => Damping::new(7, -1.0),
            "columns" => Damping::for_columns(&[1, 1], 0.1),
        },
        rows: Quantity::None("a damping pulls the command towards zero"),
        reads: ARM,
    }
    fix_orientation: FixOrientation {
        build: |h| FixOrientation::new(
            "flange",
            h.rotation * UnitQuaternion::from_euler_angles(1e-3, -2e-3, 1e-3),
        )
        .unwrap()
        .with_gain(K)
        .unwrap(),
        invalid: {
            "gain" => FixOrientation::new("flange", UnitQuaternion::identity())
                .unwrap()
                .with_gain(0.0),
            "weight" => FixOrientation::new("flange", UnitQuaternion::identity())
                .unwrap()
                .with_weight(-1.0),
        },
        // The rows are the Newton step of the rotation error, exact to first order at the goal: the
        // error's derivative is the angular Jacobian to first order in the error (a few mrad here).
        rows: error_within(K, 1e-2),
        reads: FLANGE,
    }
    follow: Follow {
        build: |_| {
            Follow::to_kinematics("flange", "target", CartesianRows::Linear)
                .with_gain(K)
                .unwrap()
                .with_max_step(INF, INF)
                .unwrap()
                .with_max_speed(INF, INF)
                .unwrap()
        },
        invalid: {
            "target" => Follow::to_pose(
                "flange",
                Isometry3::translation(f64::NAN, 0.0, 0.0),
                CartesianRows::Full,
            ),
            "gain" => Follow::to_kinematics("flange", "target", CartesianRows::Full).with_gain(1.5),
            "weight" => Follow::to_kinematics("flange", "target", CartesianRows::Full)
                .with_weight(-1.0),
        },
        rows: error(K),
        reads: FLANGE_AND_TARGET,
    }
    joint_position: JointPosition {
        build: |_| {
            // Uncapped: the rows are checked against the error's derivative; the default cap is
            // tested in guidance_default_caps.rs.
            JointPosition::new("arm", &shifted(Q_HOME, 0.01))
                .unwrap()
                .with_gain(K)
                .unwrap()
                .with_max_speed(f64::INFINITY)
                .unwrap()
        },
        invalid: {
            "target" => JointPosition::new("arm", &[f64::NAN; 7]),
            "gain" => JointPosition::new("arm", &Q_HOME).unwrap().with_gain(0.0),
            "joints" => JointPosition::for_joints("arm", &[0, 0], &[0.1, 0.1]),
        },
        rows: error(K),
        reads: ARM,
    }
    joint_velocity: JointVelocity {
        build: |_| {
            JointVelocity::new("arm", &[0.1, -0.1, 0.0, 0.2, 0.0, -0.2, 0.05]).unwrap()
        },
        invalid: {
            "target velocities" => JointVelocity::new("arm", &[f64::NAN; 7]),
            "weight" => JointVelocity::new("arm", &[0.0; 7]).unwrap().with_weight(-1.0),
        },
        rows: Quantity::None("the commanded joint velocity is a constant"),
        reads: ARM,
    }
    sensor_compliance: SensorCompliance {
        build: |_| {
            SensorCompliance::new("flange", "ft", CartesianRows::Full, &[0.01; 6]).unwrap()
        },
        invalid: {
            "gains" => SensorCompliance::new("flange", "ft", CartesianRows::Full, &[-0.01; 6]),
            "deadband" => SensorCompliance::new("flange", "ft", CartesianRows::Full, &[0.01; 6])
                .unwrap()
                .with_deadband(-1.0, 0.0),
            "weight" => SensorCompliance::new("flange", "ft", CartesianRows::Full, &[0.01; 6])
                .unwrap()
                .with_weight(-1.0),
        },
        rows: Quantity::None("the sensed wrench sets the command, not the configuration"),
        reads: FLANGE_AND_SENSOR,
    }
    stay_on_axis: StayOnAxis {
        build: |h| StayOnAxis::new("flange", h.p + 0.01 * h.across, h.axis)
            .unwrap()
            .with_gain(K)
            .unwrap()
            .with_max_speed(INF)
            .unwrap(),
        invalid: {
            "axis" => StayOnAxis::new("flange", Vector3::zeros(), Vector3::zeros()),
            "point" => StayOnAxis::new("flange", Vector3::repeat(f64::NAN), Vector3::z()),
            "gain" => StayOnAxis::new("flange", Vector3::zeros(), Vector3::z())
                .unwrap()
                .with_gain(0.0),
        },
        rows: error(K),
        reads: FLANGE,
    }
    // Regions.
    cone: Cone {
        build: |h| {
            let tilt = UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_normalize(h.across), 0.1);
            Cone::new("flange", Vector3::z(), tilt * h.axis, 0.5)
                .unwrap()
                .with_gain(K)
                .unwrap()
        },
        invalid: {
            "direction" => Cone::new("flange", Vector3::z(), Vector3::zeros(), 0.5),
            "half angle" => Cone::new("flange", Vector3::z(), Vector3::z(), -0.5),
            "gain" => Cone::new("flange", Vector3::z(), Vector3::z(), 0.5).unwrap().with_gain(0.0),
            "margin" => Cone::new("flange", Vector3::z(), Vector3::z(), 0.5)
                .unwrap()
                .with_margin(-1.0),
        },
        rows: gap(K),
        reads: FLANGE,
    }
    cylinder: Cylinder {
        build: |h| Cylinder::inside("flange", h.p + 0.01 * h.across, h.axis, 0.1, 8)
            .unwrap()
            .with_gain(K)
            .unwrap(),
        invalid: {
            "radius" => Cylinder::inside("flange", Vector3::zeros(), Vector3::z(), -0.1, 8),
            "sides" => Cylinder::inside("flange", Vector3::zeros(), Vector3::z(), 0.1, 2),
            "axis" => Cylinder::inside("flange", Vector3::zeros(), Vector3::zeros(), 0.1, 8),
            "gain" => Cylinder::inside("flange", Vector3::zeros(), Vector3::z(), 0.1, 8)
                .unwrap()
                .with_gain(0.0),
        },
        // The polygon turns with the point every cycle: only its tangent face (row 0) is the gradient of its
        // right-hand side; regions_cylinder.rs checks every face against the polygon held still.
        rows: gap_of_rows(K, |i, _| i == 0),
        reads: FLANGE,
    }
    mesh_forbidden_region: MeshForbiddenRegion {
        build: |h| MeshForbiddenRegion::cuboid(
            "flange",
            h.p + 0.15 * h.across,
            Vector3::repeat(0.05),
            0.2,
        )
        .unwrap()
        .with_gain(K)
        .unwrap(),
        invalid: {
            "bounding distance" => MeshForbiddenRegion::cuboid(
                "flange",
                Vector3::zeros(),
                Vector3::repeat(0.05),
                -1.0,
            ),
            "gain" => MeshForbiddenRegion::cuboid("flange", Vector3::zeros(), Vector3::repeat(0.05), 0.2)
                .unwrap()
                .with_gain(0.0),
        },
        // The feature rows; the step box (the last 6 rows) bounds the step by a constant.
        rows: gap_of_rows(K, |i, n| i + 6 < n),
        reads: FLANGE,
    }
    plane: Plane {
        build: |h| {
            let normal = h.target.rotation.inverse() * Vector3::z();
            let point = h.target.inverse_transform_point(&Point3::from(h.p - 0.05 * Vector3::z()));
            Plane::attached("flange", "target", normal, point.coords)
                .unwrap()
                .with_gain(K)
                .unwrap()
        },
        invalid: {
            "normal" => Plane::new("flange", Vector3::zeros(), Vector3::zeros()),
            "gain" => Plane::new("flange", Vector3::z(), Vector3::zeros()).unwrap().with_gain(0.0),
            "margin" => Plane::new("flange", Vector3::z(), Vector3::zeros())
                .unwrap()
                .with_margin(-1.0),
        },
        rows: gap(K),
        reads: FLANGE_AND_TARGET,
    }
    polytope: Polytope {
        build: |h| Polytope::aabb("flange", h.p - Vector3::repeat(0.1), h.p + Vector3::repeat(0.1))
            .unwrap()
            .with_gain(K)
            .unwrap(),
        invalid: {
            "hi" => Polytope::aabb("flange", Vector3::repeat(0.1), Vector3::repeat(-0.1)),
            "gain" => Polytope::aabb("flange", Vector3::repeat(-0.1), Vector3::repeat(0.1))
                .unwrap()
                .with_gain(0.0),
        },
        rows: gap(K),
        reads: FLANGE,
    }
    rcm: Rcm {
        build: |h| Rcm::new("flange", Vector3::z(), h.p + 0.1 * h.axis + 0.002 * h.across, 8, 0.01)
            .unwrap()
            .with_gain(K)
            .unwrap(),
        invalid: {
            "sides" => Rcm::new("flange", Vector3::z(), Vector3::zeros(), 2, 0.01),
            "tolerance" => Rcm::new("flange", Vector3::z(), Vector3::zeros(), 8, 0.0),
            "gain" => Rcm::new("flange", Vector3::z(), Vector3::zeros(), 8, 0.01)
                .unwrap()
                .with_gain(0.0),
        },
        // The polygon turns with the shaft every cycle (a vertex at the nearest point): no face alone is the
        // gradient of its right-hand side, the two faces at the vertex (rows 0 and m - 1) together are;
        // regions_rcm.rs checks every face against the polygon held still.
        rows: gap_of_row_sum(K, |i, m| i == 0 || i + 1 == m),
        reads: FLANGE,
    }
    sphere: Sphere {
        build: |h| Sphere::inside("flange", h.p + Vector3::new(0.01, 0.0, 0.0), 0.2)
            .unwrap()
            .with_gain(K)
            .unwrap(),
        invalid: {
            "radius" => Sphere::inside("flange", Vector3::zeros(), -0.2),
            "gain" => Sphere::inside("flange", Vector3::zeros(), 0.2).unwrap().with_gain(0.0),
        },
        rows: gap(K),
        reads: FLANGE,
    }
    // Limits.
    cartesian_limits: CartesianLimits {
        build: |h| CartesianLimits::new("flange")
            .with_position_box(h.p - Vector3::repeat(0.1), h.p + Vector3::repeat(0.1))
            .unwrap()
            .with_gain(K)
            .unwrap(),
        invalid: {
            "position box" => CartesianLimits::new("flange")
                .with_position_box(Vector3::repeat(0.1), Vector3::repeat(-0.1)),
            "gain" => CartesianLimits::new("flange").with_gain(0.0),
        },
        rows: gap(K),
        reads: FLANGE,
    }
    joint_acceleration_limits: JointAccelerationLimits {
        build: |_| {
            JointAccelerationLimits::new(
                "arm",
                &[10.0; 7],
                &shifted(Q_HOME, -1.0),
                &shifted(Q_HOME, 1.0),
            )
            .unwrap()
        },
        invalid: {
            "a_max" => JointAccelerationLimits::new("arm", &[0.0; 7], &[-1.0; 7], &[1.0; 7]),
        },
        rows: Quantity::None("far from its position limits, it bounds the command by a constant"),
        reads: ARM,
    }
    joint_limits: JointLimits {
        build: |_| {
            JointLimits::new("arm", &shifted(Q_HOME, -0.3), &shifted(Q_HOME, 0.3)).unwrap()
        },
        invalid: {
            "margin" => JointLimits::new("arm", &[-1.0; 7], &[1.0; 7]).unwrap().with_margin(-1.0),
            "joints" => JointLimits::new("arm", &[-1.0; 2], &[1.0; 2])
                .unwrap()
                .with_joints(&[0, 0]),
        },
        // Joint limits have the damper gain 1.
        rows: gap(1.0),
        reads: ARM,
    }
    joint_velocity_limits: JointVelocityLimits {
        build: |_| {
            JointVelocityLimits::new("arm", &[1.0; 7]).unwrap()
        },
        invalid: {
            "v_max" => JointVelocityLimits::new("arm", &[0.0; 7]),
        },
        rows: Quantity::None("it bounds the command by a constant"),
        reads: ARM,
    }
}

#[test]
fn every_library_fixture_is_run_through_the_conformance_checks() {
    let exported = reexported_fixtures(include_str!("../src/fixtures/mod.rs"));
    let mut listed: Vec<String> = CONFORMING.iter().map(|s| s.to_string()).collect();
    listed.sort();
    assert_eq!(listed, exported);
    assert_eq!(listed.len(), 19);
}
