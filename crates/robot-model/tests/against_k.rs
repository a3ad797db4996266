//! Every link's pose and Jacobian against the `k` crate as the oracle, on the Panda and on the torso with
//! two arms (a tree with prismatic, continuous and mimic joints), to 1e-12.

mod common;

use common::{PANDA_PATH, Rng, TORSO_PATH, torso};
use nalgebra::{Matrix6xX, Quaternion, UnitQuaternion};
use robot_model::{Model, panda};

/// Sets k's actuated joints by name (k moves the mimic joints from their masters).
fn set_k(chain: &k::Chain<f64>, model: &Model, q: &[f64]) {
    for (j, &v) in model.joints().iter().zip(q) {
        chain
            .find(&j.name)
            .unwrap_or_else(|| panic!("k has no joint {}", j.name))
            .set_joint_position(v)
            .unwrap();
    }
    chain.update_transforms();
}

fn compare(model: &Model, path: &str, seed: u64, samples: usize) {
    let chain = k::Chain::<f64>::from_urdf_file(path).unwrap();
    let mut rng = Rng(seed);
    let mut poses = model.link_poses();
    let mut jac = Matrix6xX::zeros(model.dof());
    let mut compared_columns = 0;
    for _ in 0..samples {
        let q = rng.config(model);
        model.forward_kinematics(&q, &mut poses).unwrap();
        set_k(&chain, model, &q);
        for (i, link) in model.links().iter().enumerate() {
            let node = chain.find_link(&link.name).expect("k has the link");
            let t = node.world_transform().unwrap();
            let ours = &poses[i];
            // Through plain arrays: k uses another nalgebra.
            let kp = [t.translation.x, t.translation.y, t.translation.z];
            for a in 0..3 {
                assert!(
                    (ours.translation.vector[a] - kp[a]).abs() < 1e-12,
                    "{}: position {a} at {q:?}",
                    link.name
                );
            }
            let theirs = UnitQuaternion::from_quaternion(Quaternion::new(
                t.rotation.w,
                t.rotation.i,
                t.rotation.j,
                t.rotation.k,
            ));
            assert!(
                ours.rotation.angle_to(&theirs) < 1e-12,
                "{}: rotation at {q:?}",
                link.name
            );

            // k's Jacobian has one column per movable joint on the path, mimic joints included: fold each
            // into its actuated master's column, scaled by the multiplier.
            model
                .link_jacobian(&poses, robot_model::LinkId::from_index(i), &mut jac)
                .unwrap();
            let serial = k::SerialChain::from_end(node);
            let kj = k::jacobian(&serial);
            let mut expect = Matrix6xX::<f64>::zeros(model.dof());
            for (c, joint) in serial.iter_joints().enumerate() {
                let (col, scale) = match model.joint_index(&joint.name) {
                    Ok(col) => (col, 1.0),
                    Err(_) => {
                        let m = model
                            .mimic_joints()
                            .iter()
                            .find(|m| m.name == joint.name)
                            .expect("a movable joint is actuated or a mimic");
                        (m.master, m.multiplier)
                    }
                };
                for r in 0..6 {
                    expect[(r, col)] += scale * kj[(r, c)];
                }
                compared_columns += 1;
            }
            for r in 0..6 {
                for c in 0..model.dof() {
                    assert!(
                        (jac[(r, c)] - expect[(r, c)]).abs() < 1e-12,
                        "{}: J[{r},{c}] = {} vs {} at {q:?}",
                        link.name,
                        jac[(r, c)],
                        expect[(r, c)]
                    );
                }
            }
        }
    }
    assert!(compared_columns > 0);
}

#[test]
fn panda_links_and_jacobians_match_k() {
    let model = panda::model();
    assert_eq!((model.dof(), model.num_links()), (7, 9));
    compare(&model, PANDA_PATH, 0x9e3779b97f4a7c15, 40);
}

#[test]
fn torso_tree_links_and_jacobians_match_k() {
    let model = torso();
    // Lift, head, 3 left arm joints, the left finger, 2 right arm joints and the jaw; 2 mimics.
    assert_eq!(model.dof(), 9);
    assert_eq!(model.mimic_joints().len(), 2);
    assert_eq!(model.num_links(), 14);
    compare(&model, TORSO_PATH, 77, 40);
}
