//! Criterion benchmark of one servo step's control part: moments in, joint rates out, no image
//! (the law, the depth estimate from forward kinematics and resolved-rate control).

use criterion::{Criterion, criterion_group, criterion_main};
use ibvs::control::{CameraModel, ControlConfig, LawSettings};
use ibvs::image::{GrayImage, Luma};
use ibvs::robot::Chain;
use ibvs::vision::RawMoments;
use ibvs::{Seen, Servo};
use std::hint::black_box;

/// A dark rectangle's mask, turned by `turn` radians about (cx, cy).
fn mask(cx: f64, cy: f64, turn: f64) -> GrayImage {
    let (s, c) = turn.sin_cos();
    GrayImage::from_fn(640, 480, |u, v| {
        let (x, y) = (f64::from(u) - cx, f64::from(v) - cy);
        let (a, b) = (c * x + s * y, -s * x + c * y);
        Luma([if a.abs() <= 90.0 && b.abs() <= 50.0 {
            255
        } else {
            0
        }])
    })
}

fn benches(c: &mut Criterion) {
    let urdf = std::fs::read_to_string("robots/motoman_upj.urdf").expect("robots/motoman_upj.urdf");
    let chain = Chain::from_urdf_str(&urdf, "base_link", "camera_optical_frame").unwrap();
    // The camera 0.35 m over the table, looking down.
    let q: Vec<f64> = [0.0, 2.5, 37.1, 0.0, 50.3, 0.0]
        .iter()
        .map(|d: &f64| d.to_radians())
        .collect();
    let camera = CameraModel {
        focal: 1081.0,
        u0: 319.5,
        v0: 239.5,
    };
    let seen = |m: &GrayImage| Seen {
        moments: RawMoments::of_mask(m),
        mask: None,
        corners: None,
    };
    let taught = seen(&mask(319.5, 239.5, 0.77));
    let current = seen(&mask(250.0, 200.0, 0.3));
    let cfg = ControlConfig::default();
    for law in [
        LawSettings::Thesis(cfg.thesis()),
        LawSettings::Tahri(cfg.tahri()),
    ] {
        let mut servo = Servo::builder(chain.clone(), camera)
            .law(law)
            .build()
            .unwrap();
        let depth = servo.depth(&q).unwrap();
        servo.teach_seen(taught.clone(), depth).unwrap();
        c.bench_function(
            &format!("servo step, control part ({})", servo.law_name()),
            |b| b.iter(|| servo.step_seen(black_box(current.clone()), black_box(&q), None)),
        );
    }
}

criterion_group!(servo, benches);
criterion_main!(servo);
