//! One servo step on a frame and the arm's joint angles, as a real camera and robot give them.
//!
//! ```sh
//! cargo run --release --example servo_step -- TAUGHT.png CURRENT.png 0,2.5,37.1,0,50.3,0
//! ```
//!
//! The joint angles (deg) put the camera 0.35 m over the table, looking down. The taught image
//! is the view at the goal, recorded at the same joint angles here for
//! brevity (a real cell records it at the taught pose). Without arguments the example uses the
//! test frame and a copy of it shifted by 20 pixels. It prints the joint velocities to command
//! for the next control period, or why the robot must stop.

use ibvs::control::CameraModel;
use ibvs::fast::FastExtractor;
use ibvs::vision::load_gray;
use ibvs::{Action, Scenario, Servo};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let taught_path = args
        .first()
        .cloned()
        .unwrap_or_else(|| "tests/data/sample_frame.png".into());
    let taught = load_gray(std::path::Path::new(&taught_path))?;
    let current = match args.get(1) {
        Some(p) => load_gray(std::path::Path::new(p))?,
        // The same view, the object 20 px further right and down.
        None => ibvs::image::GrayImage::from_fn(taught.width(), taught.height(), |u, v| {
            *taught.get_pixel(u.saturating_sub(20), v.saturating_sub(20))
        }),
    };
    let joints = args
        .get(2)
        .cloned()
        .unwrap_or_else(|| "0,2.5,37.1,0,50.3,0".into());
    let q: Vec<f64> = joints
        .split(',')
        .map(|s| s.trim().parse::<f64>().map(f64::to_radians))
        .collect::<Result<_, _>>()
        .map_err(|e| format!("joints {joints:?}: {e}"))?;

    // The arm, law and loop settings of the built-in task 1 (the tuned gains); the camera model
    // from the frame's size.
    let task = Scenario::load("task1")?;
    let camera = CameraModel {
        focal: 1081.0,
        u0: (f64::from(taught.width()) - 1.0) / 2.0,
        v0: (f64::from(taught.height()) - 1.0) / 2.0,
    };
    let mut servo = Servo::builder(task.chain()?, camera)
        .law(task.control.law()?)
        .settings(task.servo_settings())
        .front_end(&task.vision)
        .build()?;
    let mut front = FastExtractor::with_params(task.vision);

    let taught = servo.teach(&mut front, &taught, &q)?;
    let f = taught.features;
    println!(
        "taught: xg {:.1} px, yg {:.1} px, area {:.0} px, depth estimate {:.3} m",
        f[0], f[1], f[2], taught.depth
    );
    let tick = servo.step(&mut front, &current, &q);
    if let Some(law) = &tick.law {
        println!(
            "stage {}: error norm {:.3}, camera twist {:.4?}",
            law.step.stage,
            law.step.error_norm,
            law.step.twist.as_slice()
        );
    }
    match tick.action {
        Action::Move { qdot } => {
            let deg: Vec<String> = qdot
                .iter()
                .map(|w| format!("{:.3}", w.to_degrees()))
                .collect();
            println!("joint velocities (deg/s): {}", deg.join(", "));
        }
        Action::Stop(stop) => println!("stop ({}): {}", stop.cause.label(), stop.detail),
    }
    Ok(())
}
