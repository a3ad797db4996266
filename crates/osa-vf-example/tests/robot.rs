//! The robot model against finite differences and against the `k` crate as an oracle.

use nalgebra::{Isometry3, Matrix6xX, UnitQuaternion, Vector3};
use osa_vf_example::robot::{PANDA_FLANGE, Robot};

/// A small deterministic generator (xorshift) for configurations inside the joint limits.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn config(&mut self, r: &Robot) -> Vec<f64> {
        r.joints()
            .iter()
            .map(|j| j.lower + (j.upper - j.lower) * (0.05 + 0.9 * self.next()))
            .collect()
    }
}

fn k_chain() -> k::Chain<f64> {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/panda_arm.urdf");
    k::Chain::<f64>::from_urdf_file(path).unwrap()
}

#[test]
fn forward_kinematics_and_jacobian_match_k() {
    let robot = Robot::panda();
    let chain = k_chain();
    assert_eq!(chain.dof(), 7);
    let end = chain.find("panda_joint8").expect("the flange joint");
    let serial = k::SerialChain::from_end(end);
    let mut rng = Rng(0x9e3779b97f4a7c15);
    let mut frame = Isometry3::identity();
    let mut jac = Matrix6xX::zeros(7);
    for _ in 0..50 {
        let q = rng.config(&robot);
        robot.forward_kinematics(&q, &mut frame, &mut jac).unwrap();
        chain.set_joint_positions(&q).unwrap();
        chain.update_transforms();
        let t = end.world_transform().unwrap();
        // Compare through plain arrays (k uses nalgebra 0.30).
        let kp = [t.translation.x, t.translation.y, t.translation.z];
        let kq = [t.rotation.i, t.rotation.j, t.rotation.k, t.rotation.w];
        for a in 0..3 {
            assert!((frame.translation.vector[a] - kp[a]).abs() < 1e-12, "{q:?}");
        }
        let ours = frame.rotation;
        let theirs =
            UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(kq[3], kq[0], kq[1], kq[2]));
        assert!(ours.angle_to(&theirs) < 1e-12, "{q:?}");
        let kj = k::jacobian(&serial);
        assert_eq!((kj.nrows(), kj.ncols()), (6, 7));
        for r in 0..6 {
            for c in 0..7 {
                assert!(
                    (jac[(r, c)] - kj[(r, c)]).abs() < 1e-12,
                    "J[{r},{c}] at {q:?}"
                );
            }
        }
    }
}

#[test]
fn jacobian_matches_finite_differences() {
    let robot = Robot::panda();
    let mut rng = Rng(12345);
    let mut frame = Isometry3::identity();
    let mut jac = Matrix6xX::zeros(7);
    let h = 1e-6;
    for _ in 0..20 {
        let q = rng.config(&robot);
        robot.forward_kinematics(&q, &mut frame, &mut jac).unwrap();
        for j in 0..7 {
            let mut qp = q.clone();
            let mut qm = q.clone();
            qp[j] += h;
            qm[j] -= h;
            let tp = robot.tip_frame(&qp).unwrap();
            let tm = robot.tip_frame(&qm).unwrap();
            let v = (tp.translation.vector - tm.translation.vector) / (2.0 * h);
            // Angular velocity: the rotation vector of R(q+h) R(q-h)^T over 2h (base frame).
            let w: Vector3<f64> = (tp.rotation * tm.rotation.inverse()).scaled_axis() / (2.0 * h);
            for k in 0..3 {
                assert!((jac[(k, j)] - v[k]).abs() < 1e-8, "linear J[{k},{j}]");
                assert!((jac[(3 + k, j)] - w[k]).abs() < 1e-8, "angular J[{k},{j}]");
            }
        }
        // The frame agrees with the plain FK.
        let t = robot.tip_frame(&q).unwrap();
        assert!((t.translation.vector - frame.translation.vector).norm() < 1e-14);
    }
}

#[test]
fn flange_link_and_chain_metadata() {
    let robot = Robot::panda();
    assert_eq!(robot.tip_link(), PANDA_FLANGE);
    assert_eq!(robot.name(), "panda");
    let names: Vec<_> = robot.joints().iter().map(|j| j.name.as_str()).collect();
    assert_eq!(names[0], "panda_joint1");
    assert_eq!(names[6], "panda_joint7");
    let mut q = vec![10.0, -10.0, 0.0, 0.0, 0.0, -1.0, 5.0];
    robot.clamp_to_limits(&mut q);
    assert_eq!(q, vec![2.8973, -1.7628, 0.0, -0.0698, 0.0, -0.0175, 2.8973]);
}
