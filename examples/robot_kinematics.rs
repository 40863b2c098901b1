//! Loads the UPJ-class arm from its URDF and prints the camera pose and the Jacobian.
//!
//! ```sh
//! cargo run --example robot_kinematics -- robots/motoman_upj.urdf 0,10,-20,0,-60,0
//! ```
//!
//! Joint values in degrees; the camera frame is `camera_optical_frame`.

use ibvs::robot::Chain;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let path = args
        .next()
        .unwrap_or_else(|| "robots/motoman_upj.urdf".into());
    let joints = args.next().unwrap_or_else(|| "0,0,0,0,0,0".into());
    let urdf = std::fs::read_to_string(&path).map_err(|e| format!("{path}: {e}"))?;
    let chain = Chain::from_urdf_str(&urdf, "base_link", "camera_optical_frame")?;
    let q: Vec<f64> = joints
        .split(',')
        .map(|s| s.trim().parse::<f64>().map(f64::to_radians))
        .collect::<Result<_, _>>()
        .map_err(|e| format!("joints {joints:?}: {e}"))?;
    let pose = chain.fk(&q)?;
    let t = pose.translation.vector;
    let (roll, pitch, yaw) = pose.rotation.euler_angles();
    println!("{} joints; camera at q = {joints} deg:", chain.dof());
    println!("  position (m): {:.4} {:.4} {:.4}", t.x, t.y, t.z);
    println!(
        "  roll pitch yaw (deg): {:.2} {:.2} {:.2}",
        roll.to_degrees(),
        pitch.to_degrees(),
        yaw.to_degrees()
    );
    // Rows vx vy vz wx wy wz of the camera in the base frame, one column per joint.
    let j = chain.jacobian(&q)?;
    println!("Jacobian (base frame, rows vx vy vz wx wy wz):");
    for r in 0..j.nrows() {
        let row: Vec<String> = (0..j.ncols())
            .map(|c| format!("{:8.4}", j[(r, c)]))
            .collect();
        println!("  {}", row.join(" "));
    }
    let sv = j.clone().svd(false, false).singular_values;
    println!("smallest singular value: {:.4}", sv.min());
    Ok(())
}
