//! Criterion benchmarks of the fast CPU front end on a 640x480 frame (one thread).

use criterion::{Criterion, criterion_group, criterion_main};
use ibvs::fast::{DiskMorph, FastExtractor, Isa, Max, Min, MorphScheme};
use ibvs::vision::{FeatureExtractor, Params};
use image::{GrayImage, Luma};
use std::hint::black_box;

fn frame(w: u32, h: u32) -> GrayImage {
    let mut x = 0x9E37_79B9u32;
    GrayImage::from_fn(w, h, |u, v| {
        x ^= x << 13;
        x ^= x >> 17;
        x ^= x << 5;
        let (du, dv) = (u as f64 - 320.0, v as f64 - 240.0);
        let inside = (du / 120.0).powi(2) + (dv / 70.0).powi(2) <= 1.0;
        let bg = 150.0 + 60.0 * (u as f64 / 200.0).sin() * (v as f64 / 150.0).cos();
        let base = if inside { 50.0 } else { bg };
        Luma([(base + f64::from(x >> 28) - 8.0).clamp(0.0, 255.0) as u8])
    })
}

fn benches(c: &mut Criterion) {
    let img = frame(640, 480);
    for isa in Isa::supported() {
        for scheme in MorphScheme::ALL {
            let mut fast = FastExtractor::new(640, 480, Params::default())
                .with_isa(isa)
                .unwrap()
                .with_closing(scheme);
            let name = format!("fast extract 640x480 {} {}", isa.name(), scheme.name());
            c.bench_function(&name, |b| b.iter(|| fast.extract(black_box(&img)).unwrap()));
        }
    }
    for scheme in MorphScheme::ALL {
        let mut morph = DiskMorph::with_scheme(640, 480, 10, scheme);
        let (mut d, mut e) = (vec![0u8; 640 * 480], vec![0u8; 640 * 480]);
        let name = format!("fast closing r=10 640x480 {} (baseline isa)", scheme.name());
        c.bench_function(&name, |b| {
            b.iter(|| {
                morph.apply::<Max>(black_box(img.as_raw()), &mut d);
                morph.apply::<Min>(&d, &mut e);
            })
        });
        // The closing as the pipeline runs it (one sweep through the decomposition).
        let name = format!("fast close r=10 640x480 {} (baseline isa)", scheme.name());
        c.bench_function(&name, |b| {
            b.iter(|| morph.close(black_box(img.as_raw()), &mut d, &mut e, &mut ()))
        });
    }
}

criterion_group!(fast, benches);
criterion_main!(fast);
