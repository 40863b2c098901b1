//! A batch of frames through the GPU front end, checked against the CPU reference.
//!
//! ```sh
//! cargo run --release --example gpu_batch            # the adapter wgpu picks
//! WGPU_ADAPTER_NAME=llvmpipe cargo run --release --example gpu_batch
//! ```
//!
//! Needs a GPU adapter (a software one such as Mesa's lavapipe will do); says so and exits
//! with status 1 when there is none.

use ibvs::gpu::{GpuContext, GpuExtractor};
use ibvs::vision::{FeatureExtractor, Params, ReferenceExtractor};
use image::GrayImage;
use std::sync::Arc;

/// A dark ellipse on a lit background, moving with `k`.
fn frame(k: u32) -> GrayImage {
    GrayImage::from_fn(320, 240, |u, v| {
        let (x, y) = (
            f64::from(u) - 120.0 - f64::from(4 * k),
            f64::from(v) - 110.0,
        );
        if (x / 60.0).powi(2) + (y / 35.0).powi(2) <= 1.0 {
            image::Luma([40])
        } else {
            image::Luma([170 + ((u + 3 * v + k) % 23) as u8])
        }
    })
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let ctx = match GpuContext::from_env() {
        Ok(c) => c,
        Err(e) => {
            eprintln!("no GPU adapter: {e}");
            std::process::exit(1);
        }
    };
    println!("adapter: {}", ctx.describe());
    let params = Params::default();
    let mut gpu = GpuExtractor::new(Arc::new(ctx), params, 8)?;
    let mut reference = ReferenceExtractor { params };
    let frames: Vec<GrayImage> = (0..8).map(frame).collect();
    let results = gpu.extract_batch(&frames);
    for (k, (r, f)) in results.into_iter().zip(&frames).enumerate() {
        let r = r?;
        let exact = reference.extract(f)?;
        println!(
            "frame {k}: threshold {}, area {} px, equal to the CPU reference: {}",
            r.threshold,
            r.moments.area(),
            r.moments == exact.moments && r.threshold == exact.threshold
        );
    }
    Ok(())
}
