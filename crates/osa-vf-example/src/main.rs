//! osaVFExample: a simulated 7-joint arm under virtual fixtures (being written).

fn main() {
    println!("osa-vf-example: being written");
}
