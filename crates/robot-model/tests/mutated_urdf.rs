//! Mutated URDFs never panic the loader: every mutation of the torso's text either loads (and then evaluates
//! without panicking) or is an error.

mod common;

use common::{Rng, TORSO_PATH};
use nalgebra::Matrix6xX;
use robot_model::{LinkId, Model};

/// Replacements for one token of the text: numbers made non-finite, negative, huge or empty, names changed
/// to other names (making cycles, unknown links, second parents).
const REPLACEMENTS: &[&str] = &[
    "nan",
    "inf",
    "-inf",
    "-1",
    "0",
    "1e308",
    "",
    "base_link",
    "torso",
    "l_hand",
    "r_jaw",
    "r_jaw_follower",
    "l_finger_a_joint",
    "fixed",
    "floating",
    "continuous",
    "prismatic",
    "ghost",
];

#[test]
fn mutations_load_or_fail_without_panicking() {
    let text = std::fs::read_to_string(TORSO_PATH).unwrap();
    // The places a mutation lands: every attribute value.
    let values: Vec<(usize, usize)> = text
        .match_indices("=\"")
        .filter_map(|(i, _)| {
            let start = i + 2;
            text[start..].find('"').map(|len| (start, start + len))
        })
        .collect();
    assert!(values.len() > 100);
    let mut rng = Rng(2024);
    let (mut loaded, mut refused) = (0, 0);
    for _ in 0..1500 {
        let mut t = text.clone();
        // One to three mutations, applied from the back so earlier spans stay valid.
        let mut spans: Vec<(usize, usize)> = (0..1 + (rng.next() * 3.0) as usize)
            .map(|_| values[(rng.next() * values.len() as f64) as usize])
            .collect();
        spans.sort();
        spans.dedup();
        for &(a, b) in spans.iter().rev() {
            let r = REPLACEMENTS[(rng.next() * REPLACEMENTS.len() as f64) as usize];
            t.replace_range(a..b, r);
        }
        match Model::from_urdf_str(&t) {
            Ok(m) => {
                loaded += 1;
                let q = rng.config(&m);
                let mut poses = m.link_poses();
                let mut jac = Matrix6xX::zeros(m.dof());
                m.forward_kinematics(&q, &mut poses).unwrap();
                for i in 0..m.num_links() {
                    m.link_jacobian(&poses, LinkId::from_index(i), &mut jac)
                        .unwrap();
                }
                let _ = m.joint_limits("q");
                let _ = m.joint_velocity_limits("q");
            }
            Err(e) => {
                refused += 1;
                assert!(!e.to_string().is_empty());
            }
        }
    }
    // Both outcomes occur, so the mutations reach the checks.
    assert!(
        loaded > 100 && refused > 100,
        "loaded {loaded}, refused {refused}"
    );
}
