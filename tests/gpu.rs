//! The GPU front end equals the CPU reference bit for bit (docs/reference.md 2.2-2.6 and 3): the four
//! stage images, the gain, Otsu's threshold (eq. 2.8/2.9) and every raw moment of eq. 3.1 up to
//! order 6, on random frames of random sizes and on frames with the simulator's disturbances.
//!
//! Without an adapter these tests print that they skipped; with `IBVS_REQUIRE_GPU=1` a missing
//! adapter fails them. On a mismatch both images are written to a temporary folder.

use ibvs::gpu::{GpuContext, GpuExtractor};
use ibvs::vision::{
    FeatureExtractor, Params, Polarity, RawMoments, ReferenceExtractor, VisionError, preprocess,
};
use image::{GrayImage, Luma};
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::sync::{Arc, OnceLock};

fn gpu() -> Option<Arc<GpuContext>> {
    static CTX: OnceLock<Option<Arc<GpuContext>>> = OnceLock::new();
    CTX.get_or_init(|| match GpuContext::from_env() {
        Ok(ctx) => {
            eprintln!("GPU tests run on: {}", ctx.describe());
            Some(Arc::new(ctx))
        }
        Err(e) => {
            if std::env::var("IBVS_REQUIRE_GPU").as_deref() == Ok("1") {
                panic!("IBVS_REQUIRE_GPU=1 but no GPU adapter: {e}");
            }
            eprintln!("SKIPPED: no GPU adapter ({e}); set IBVS_REQUIRE_GPU=1 to fail instead");
            None
        }
    })
    .clone()
}

/// Writes the input and both versions of a stage image, returns the folder.
fn dump(label: &str, stage: &str, input: &GrayImage, cpu: &GrayImage, gpu: &GrayImage) -> String {
    let dir = tempfile::Builder::new()
        .prefix("ibvs-gpu-mismatch-")
        .tempdir()
        .map(|d| d.keep())
        .unwrap_or_else(|_| std::env::temp_dir());
    let _ = input.save(dir.join(format!("{label}-input.png")));
    let _ = cpu.save(dir.join(format!("{label}-{stage}-cpu.png")));
    let _ = gpu.save(dir.join(format!("{label}-{stage}-gpu.png")));
    dir.display().to_string()
}

/// Runs the frame on both backends and asserts that everything is identical.
fn assert_same(ctx: &Arc<GpuContext>, params: Params, frame: &GrayImage, label: &str) {
    let mut g = GpuExtractor::new(ctx.clone(), params, 2).expect("GPU extractor");
    let cpu = preprocess(frame, &params);
    let got = g.result_and_stages(frame);
    match (cpu, got) {
        (Ok(c), Ok((result, s))) => {
            for (stage, a, b) in [
                ("closed", &c.closed, &s.closed),
                ("enhanced", &c.enhanced, &s.enhanced),
                ("binary", &c.binary, &s.binary),
                ("mask", &c.mask, &s.mask),
            ] {
                if a != b {
                    let at = a
                        .as_raw()
                        .iter()
                        .zip(b.as_raw())
                        .position(|(x, y)| x != y)
                        .map(|i| (i % a.width() as usize, i / a.width() as usize));
                    panic!(
                        "{label}: {stage} differs first at {at:?}; images written to {}",
                        dump(label, stage, frame, a, b)
                    );
                }
            }
            assert_eq!(c.gain, s.gain, "{label}: gain");
            assert_eq!(c.threshold, s.threshold, "{label}: threshold");
            assert_eq!(result.threshold, c.threshold, "{label}: result threshold");
            assert_eq!(result.sum, c.gain.sum, "{label}: pixel sum");
            let m = RawMoments::of_mask(&c.mask);
            for p in 0..=6 {
                for q in 0..=6 - p {
                    assert_eq!(result.moments.get(p, q), m.get(p, q), "{label}: m{p}{q}");
                }
            }
        }
        (Err(a), Err(b)) => assert_eq!(a, b, "{label}: errors"),
        (a, b) => panic!(
            "{label}: CPU gave {:?}, GPU gave {:?}",
            a.map(|s| s.threshold),
            b.map(|(r, _)| r.threshold)
        ),
    }
}

/// The simulator's disturbances, generated here.
#[derive(Debug, Clone, Copy)]
enum Disturbance {
    None,
    Speckles,
    Dark,
    Uneven,
    Occlusion,
    Noise,
}

const DISTURBANCES: [Disturbance; 6] = [
    Disturbance::None,
    Disturbance::Speckles,
    Disturbance::Dark,
    Disturbance::Uneven,
    Disturbance::Occlusion,
    Disturbance::Noise,
];

/// A dark elliptical object on a lighter textured background, then the disturbance.
fn scene(w: u32, h: u32, seed: u64, d: Disturbance) -> GrayImage {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let bg: i32 = rng.gen_range(120..230);
    let obj: i32 = rng.gen_range(5..100);
    let amp: i32 = rng.gen_range(0..25);
    let (cx, cy) = (rng.gen_range(0.0..w as f64), rng.gen_range(0.0..h as f64));
    let (ax, ay) = (
        rng.gen_range(0.5..(w as f64 / 2.0).max(1.0)),
        rng.gen_range(0.5..(h as f64 / 2.0).max(1.0)),
    );
    let occ = (
        rng.gen_range(0..w),
        rng.gen_range(0..h),
        rng.gen_range(1..=w.div_ceil(3)),
        rng.gen_range(1..=h.div_ceil(3)),
    );
    let mut img = GrayImage::new(w, h);
    for y in 0..h {
        for x in 0..w {
            let (dx, dy) = ((x as f64 - cx) / ax, (y as f64 - cy) / ay);
            let mut v = if dx * dx + dy * dy <= 1.0 { obj } else { bg };
            v += rng.gen_range(-amp..=amp);
            match d {
                Disturbance::None => {}
                Disturbance::Speckles => {
                    if rng.gen_ratio(1, 50) {
                        v = if rng.gen_bool(0.5) { 0 } else { 255 };
                    }
                }
                Disturbance::Dark => v = v * 3 / 10,
                Disturbance::Uneven => {
                    v = v * (40 + 60 * x as i32 / w as i32) / 100 + 20 * y as i32 / h as i32
                }
                Disturbance::Occlusion => {
                    if x >= occ.0 && x < occ.0 + occ.2 && y >= occ.1 && y < occ.1 + occ.3 {
                        v = bg + 20;
                    }
                }
                Disturbance::Noise => v = rng.gen_range(0..256),
            }
            img.put_pixel(x, y, Luma([v.clamp(0, 255) as u8]));
        }
    }
    img
}

fn params(radius: u32, speckle_radius: u32, light: bool) -> Params {
    Params {
        radius,
        speckle_radius,
        polarity: if light {
            Polarity::Light
        } else {
            Polarity::Dark
        },
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 32, ..ProptestConfig::default() })]

    /// Random sizes (mostly not multiples of 4, of the 16x16 moment tiles or of a pass's
    /// 32-pixel runs), radii 0..=30 (the decomposition's chains and the chord scheme where it
    /// has none), polarities and disturbances.
    #[test]
    fn random_frames_match_the_reference(
        w in 1u32..150,
        h in 1u32..110,
        seed in any::<u64>(),
        r in 0u32..=30,
        rs in 0u32..=4,
        light in any::<bool>(),
        d in 0usize..DISTURBANCES.len(),
    ) {
        let Some(ctx) = gpu() else { return Ok(()) };
        let frame = scene(w, h, seed, DISTURBANCES[d]);
        assert_same(&ctx, params(r, rs, light), &frame, &format!("random-{w}x{h}-r{r}-rs{rs}-{seed}"));
    }
}

#[test]
fn every_disturbance_matches_at_vga() {
    let Some(ctx) = gpu() else { return };
    for (i, d) in DISTURBANCES.iter().enumerate() {
        let frame = scene(640, 480, 1000 + i as u64, *d);
        assert_same(&ctx, Params::default(), &frame, &format!("vga-{d:?}"));
    }
}

#[test]
fn degenerate_and_extreme_sizes_match() {
    let Some(ctx) = gpu() else { return };
    for (w, h) in [
        (1, 1),
        (2, 1),
        (1, 2),
        (3, 5),
        (4096, 1),
        (1, 4096),
        (65, 17),
        (63, 15),
    ] {
        for (k, d) in [Disturbance::None, Disturbance::Noise].iter().enumerate() {
            let frame = scene(w, h, 7 + k as u64, *d);
            assert_same(
                &ctx,
                params(3, 1, false),
                &frame,
                &format!("size-{w}x{h}-{d:?}"),
            );
        }
    }
    // All black: the gain of eq. 2.7 is undefined on both.
    assert_same(&ctx, Params::default(), &GrayImage::new(33, 7), "all-black");
    // Beyond the reference's largest side: the same size error on both.
    let side = ibvs::vision::MAX_SIDE + 1;
    assert_same(
        &ctx,
        Params::default(),
        &GrayImage::new(side, 1),
        "too-wide",
    );
    // One gray level: Otsu has no threshold on both.
    assert_same(
        &ctx,
        Params::default(),
        &GrayImage::from_pixel(9, 9, Luma([77])),
        "flat",
    );
}

#[test]
fn a_large_frame_matches() {
    let Some(ctx) = gpu() else { return };
    let frame = scene(2048, 2048, 42, Disturbance::Uneven);
    assert_same(&ctx, params(4, 2, false), &frame, "2048x2048");
}

/// Batched submission (one per batch, two sets of buffers, mixed sizes, errors in between)
/// gives each frame the reference's result, in order.
#[test]
fn batches_match_frame_by_frame() {
    let Some(ctx) = gpu() else { return };
    let p = Params::default();
    let mut frames: Vec<GrayImage> = (0..7)
        .map(|i| {
            scene(
                96,
                64,
                50 + i,
                DISTURBANCES[i as usize % DISTURBANCES.len()],
            )
        })
        .collect();
    frames.insert(3, GrayImage::new(96, 64));
    frames.insert(5, GrayImage::new(0, 0));
    frames.push(scene(31, 9, 3, Disturbance::Speckles));
    frames.push(scene(96, 64, 4, Disturbance::Occlusion));
    let mut cpu = ReferenceExtractor { params: p };
    let want: Vec<_> = frames.iter().map(|f| cpu.extract(f)).collect();
    assert_eq!(want[3], Err(VisionError::AllBlack));
    // Both ways of running a batch: one dispatch per pass for all frames, or frame by frame.
    for layered in [true, false] {
        let mut gpu = GpuExtractor::new(ctx.clone(), p, 3)
            .expect("GPU extractor")
            .with_layered(layered);
        let got = gpu.extract_batch(&frames);
        assert_eq!(got.len(), frames.len());
        for (i, (w, g)) in want.iter().zip(&got).enumerate() {
            assert_eq!(w, g, "frame {i}, layered {layered}");
        }
        // Reusing the same buffers for a second pass gives the same results again.
        assert_eq!(gpu.extract_batch(&frames), got, "layered {layered}");
    }
}

#[test]
fn backend_gpu_opens_the_gpu() {
    let Some(_) = gpu() else { return };
    let opened = ibvs::backend::open(ibvs::backend::BackendKind::Gpu, Params::default())
        .expect("gpu backend");
    assert_eq!(opened.extractor.name(), "gpu");
    assert!(opened.notice.unwrap_or_default().contains("GPU adapter"));
}

/// The frames the simulator feeds the front end (taught, initial, each stage switch, final) of
/// every built-in scenario: the GPU equals the CPU on each.
#[test]
fn frames_of_every_builtin_scenario_equal_the_cpu() {
    let Some(ctx) = gpu() else { return };
    for (name, _) in ibvs::sim::BUILTIN {
        let sc = ibvs::sim::Scenario::load(name).expect("built-in scenario");
        let mut cpu = ibvs::backend::open(ibvs::backend::BackendKind::Cpu, sc.vision)
            .expect("CPU backend")
            .extractor;
        let result = ibvs::sim::simulate(
            &sc,
            cpu.as_mut(),
            &ibvs::sim::RunOptions::default(),
            &mut |_, _, _| {},
        )
        .expect("simulation");
        assert!(result.frames.len() >= 3, "{name}: frames kept");
        for (frame_name, frame) in &result.frames {
            assert_same(&ctx, sc.vision, frame, &format!("{name}-{frame_name}"));
        }
    }
}

/// `ibvs run task1` logs the same rows, bit for bit, on the GPU and on the CPU.
#[test]
fn task1_log_is_identical_on_gpu_and_cpu() {
    let Some(ctx) = gpu() else { return };
    let sc = ibvs::sim::Scenario::load("task1").expect("built-in scenario");
    let dir = tempfile::tempdir().expect("temp dir");
    let mut logs = Vec::new();
    let mut cpu = ibvs::backend::open(ibvs::backend::BackendKind::Cpu, sc.vision)
        .expect("CPU backend")
        .extractor;
    let mut gpu_ex = GpuExtractor::new(ctx.clone(), sc.vision, 1).expect("GPU extractor");
    let extractors: [(&str, &mut dyn FeatureExtractor); 2] =
        [("cpu", cpu.as_mut()), ("gpu", &mut gpu_ex)];
    for (label, ex) in extractors {
        let options = ibvs::sim::RunOptions {
            skip_frames: true,
            ..Default::default()
        };
        let result = ibvs::sim::simulate(&sc, ex, &options, &mut |_, _, _| {}).expect("simulation");
        assert!(result.converged, "{label}: task1 converges");
        let out = dir.path().join(label);
        ibvs::report::output::write_run(&result, &out, false).expect("outputs");
        logs.push(std::fs::read(out.join("log.csv")).expect("log.csv"));
    }
    assert!(
        logs[0] == logs[1],
        "log.csv differs between the CPU and the GPU"
    );
}

/// `examples/gpu_fill.wgsl`'s frame, drawn on the CPU.
fn gpu_fill_reference(w: u32, h: u32, c: (u32, u32), a: (u32, u32)) -> GrayImage {
    GrayImage::from_fn(w, h, |x, y| {
        let (dx, dy) = (i64::from(x) - i64::from(c.0), i64::from(y) - i64::from(c.1));
        let (ax2, ay2) = (i64::from(a.0 * a.0), i64::from(a.1 * a.1));
        let v = if dx * dx * ay2 + dy * dy * ax2 <= ax2 * ay2 {
            40
        } else {
            150 + 60 * x / w + (x * 7 + y * 13) % 9
        };
        Luma([v as u8])
    })
}

/// Frames drawn on the device by the example's shader and taken from the caller's buffer by
/// `GpuExtractor::submit_device_frames` (on a context made with `GpuContext::from_device`):
/// threshold, pixel sum and every moment equal the CPU reference of the same frames, and the
/// device-side result records hold what the CPU reads.
#[test]
fn frames_on_the_callers_device_match_the_reference() {
    use wgpu::util::DeviceExt;
    let Some(ctx) = gpu() else { return };
    let dev = Arc::new(
        GpuContext::from_device(ctx.device().clone(), ctx.queue().clone()).expect("own device"),
    );
    let device = dev.device();
    // Width not a multiple of 4: the raw layout differs from the strided one.
    let (w, h) = (203u32, 117u32);
    let shapes = [
        ((100, 60), (40, 25)),
        ((20, 100), (15, 30)),
        ((150, 20), (60, 12)),
    ];
    let frame_words = (w * h).div_ceil(4);
    let frames = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("frames"),
        size: u64::from(frame_words) * 4 * shapes.len() as u64,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        mapped_at_creation: false,
    });
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("gpu_fill.wgsl"),
        source: wgpu::ShaderSource::Wgsl(include_str!("../examples/gpu_fill.wgsl").into()),
    });
    let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some("fill"),
        layout: None,
        module: &module,
        entry_point: Some("main"),
        compilation_options: Default::default(),
        cache: None,
    });
    let mut enc = device.create_command_encoder(&Default::default());
    for (z, (c, a)) in shapes.iter().enumerate() {
        let fill: [u32; 7] = [w, h, z as u32 * frame_words, c.0, c.1, a.0, a.1];
        let uniform = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("fill"),
            contents: bytemuck::cast_slice(&fill),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("fill"),
            layout: &pipeline.get_bind_group_layout(0),
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: uniform.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: frames.as_entire_binding(),
                },
            ],
        });
        let mut pass = enc.begin_compute_pass(&Default::default());
        pass.set_pipeline(&pipeline);
        pass.set_bind_group(0, &bind, &[]);
        pass.dispatch_workgroups(frame_words.div_ceil(256), 1, 1);
    }
    dev.queue().submit([enc.finish()]);
    let params = Params::default();
    let mut ex = GpuExtractor::new(dev.clone(), params, shapes.len()).expect("GPU extractor");
    let batch = ex
        .submit_device_frames(&frames, w, h, shapes.len())
        .expect("device batch");
    assert_eq!(batch.len(), shapes.len());
    let results = batch.results().clone();
    let got = ex.read_device_batch(batch);
    let mut cpu = ReferenceExtractor { params };
    for (z, (c, a)) in shapes.iter().enumerate() {
        let want = cpu.extract(&gpu_fill_reference(w, h, *c, *a));
        assert_eq!(got[z], want, "frame {z}");
        assert!(want.expect("a frame with an object").moments.area() > 0);
    }
    // The records are still on the device: copy them out and compare with what was read.
    let words = ibvs::gpu::RESULT_WORDS as u64 * shapes.len() as u64;
    let staging = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("check"),
        size: words * 4,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let mut enc = device.create_command_encoder(&Default::default());
    enc.copy_buffer_to_buffer(&results, 0, &staging, 0, words * 4);
    dev.queue().submit([enc.finish()]);
    staging.map_async(wgpu::MapMode::Read, .., |_| {});
    device
        .poll(wgpu::PollType::wait_indefinitely())
        .expect("poll");
    let rec: Vec<u32> =
        bytemuck::cast_slice(&staging.get_mapped_range(..).expect("mapped")).to_vec();
    for (z, g) in got.iter().enumerate() {
        let r = &rec[z * ibvs::gpu::RESULT_WORDS as usize..][..ibvs::gpu::RESULT_WORDS as usize];
        assert_eq!(&ibvs::gpu::decode_record(r), g, "frame {z}: device record");
    }
    // A record cut short is an error, not a panic.
    assert!(ibvs::gpu::decode_record(&rec[..3]).is_err());
}
