//! Prints the tool point and axes at a configuration: `cargo run -p osa-vf-example --example fk -- q1 .. q7 [tool_z]`.
fn main() {
    let a: Vec<f64> = std::env::args()
        .skip(1)
        .map(|s| s.parse().unwrap())
        .collect();
    let r = osa_vf_example::Robot::panda();
    let t = r.tip_frame(&a[..7]).unwrap();
    let tz = a.get(7).copied().unwrap_or(0.0);
    let p = t * nalgebra::Point3::new(0.0, 0.0, tz);
    println!(
        "flange {:?}\ntool {:?}\nz axis {:?}",
        t.translation.vector.as_slice(),
        p.coords.as_slice(),
        (t.rotation * nalgebra::Vector3::z()).as_slice()
    );
}
