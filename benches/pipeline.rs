//! Criterion benchmarks of the front end: per stage and whole pipeline, for the CPU reference,
//! `backend::open(Cpu)` and the GPU (when an adapter exists).
//!
//! Sizes come from `IBVS_BENCH_SIZES` (e.g. `640x480,1920x1080,4096x3072`; default 640x480).

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use ibvs::backend::{self, BackendKind};
use ibvs::gpu::{GpuContext, GpuExtractor};
use ibvs::vision::{
    self, FeatureExtractor, GainTable, Params, binarize, close, enhance, histogram, open_mask,
    otsu_threshold,
};
use image::{GrayImage, Luma};
use rand::{Rng, SeedableRng};
use std::hint::black_box;
use std::sync::Arc;

fn frame(w: u32, h: u32, seed: u64) -> GrayImage {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let (cx, cy) = (w as f64 * 0.5, h as f64 * 0.5);
    let (ax, ay) = (w as f64 * 0.2, h as f64 * 0.15);
    GrayImage::from_fn(w, h, |x, y| {
        let (dx, dy) = ((x as f64 - cx) / ax, (y as f64 - cy) / ay);
        let base = if dx * dx + dy * dy <= 1.0 {
            40
        } else {
            150 + (60 * x / w) as i32
        };
        Luma([(base + rng.gen_range(-12..=12)).clamp(0, 255) as u8])
    })
}

fn sizes() -> Vec<(u32, u32)> {
    std::env::var("IBVS_BENCH_SIZES")
        .unwrap_or_else(|_| "640x480".into())
        .split(',')
        .filter_map(|s| {
            let (w, h) = s.trim().split_once('x')?;
            Some((w.parse().ok()?, h.parse().ok()?))
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let p = Params::default();
    let gpu = match GpuContext::from_env() {
        Ok(ctx) => {
            eprintln!("GPU benches on: {}", ctx.describe());
            Some(Arc::new(ctx))
        }
        Err(e) => {
            eprintln!("GPU benches skipped: {e}");
            None
        }
    };
    for (w, h) in sizes() {
        let img = frame(w, h, 1);
        let label = format!("{w}x{h}");
        let mut g = c.benchmark_group(format!("reference-stages/{label}"));
        g.sample_size(10);
        let gain = GainTable::of_image(&img).expect("frame is not black");
        let closed = close(&img, p.radius);
        let enh = enhance(&img, &closed, &gain);
        let t = otsu_threshold(&histogram(&enh)).expect("two levels");
        let bin = binarize(&enh, t, p.polarity);
        let mask = open_mask(&bin, p.speckle_radius);
        g.bench_function("closing", |b| b.iter(|| close(black_box(&img), p.radius)));
        g.bench_function("gain", |b| b.iter(|| enhance(&img, &closed, &gain)));
        g.bench_function("histogram+otsu", |b| {
            b.iter(|| otsu_threshold(&histogram(&enh)))
        });
        g.bench_function("binarize", |b| b.iter(|| binarize(&enh, t, p.polarity)));
        g.bench_function("speckle", |b| b.iter(|| open_mask(&bin, p.speckle_radius)));
        g.bench_function("moments", |b| b.iter(|| vision::RawMoments::of_mask(&mask)));
        g.finish();

        let mut g = c.benchmark_group(format!("pipeline/{label}"));
        g.sample_size(10);
        g.throughput(Throughput::Elements(1));
        let mut reference = vision::ReferenceExtractor { params: p };
        g.bench_function("reference", |b| b.iter(|| reference.extract(&img)));
        let mut cpu = backend::open(BackendKind::Cpu, p)
            .expect("cpu backend")
            .extractor;
        g.bench_function(BenchmarkId::new("cpu", cpu.name().to_string()), |b| {
            b.iter(|| cpu.extract(&img))
        });
        if let Some(ctx) = &gpu {
            let mut one = GpuExtractor::new(ctx.clone(), p, 1).expect("gpu");
            g.bench_function("gpu-latency", |b| b.iter(|| one.extract(&img)));
            let batch = 8;
            let frames: Vec<GrayImage> = (0..batch).map(|s| frame(w, h, s as u64)).collect();
            let mut many = GpuExtractor::new(ctx.clone(), p, batch).expect("gpu");
            g.throughput(Throughput::Elements(batch as u64));
            g.bench_function("gpu-batched", |b| b.iter(|| many.extract_batch(&frames)));
        }
        g.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
