//! The fast CPU front end equals the reference bit for bit (docs/reference.md 2): every stage image,
//! the gain table, the threshold and the exact moments, on property-test corpora and on held-out
//! 640x480 frames, with the kernels of every instruction set the CPU has (NEON too, in the
//! aarch64 build that `.ci/run` runs under qemu-user); and in steady state it allocates nothing.

use ibvs::fast::{FastExtractor, Isa, MorphScheme};
use ibvs::frames::FrameProcessor;
use ibvs::vision::{self, FeatureExtractor, Params, Polarity, ReferenceExtractor};
use image::{GrayImage, Luma};
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Counts the allocations of the threads that ask for it, each into the counter it names.
struct Counting;
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);
/// The allocations of a pool's threads, counted apart from [`ALLOCATIONS`] so that tests running
/// at the same time do not see them.
static POOL_ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);
/// The same, for the pool reading a file by position.
static FILE_POOL_ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);
thread_local! {
    static COUNTING: Cell<Option<&'static AtomicUsize>> = const { Cell::new(None) };
}

fn count() {
    if let Some(counter) = COUNTING.try_with(Cell::get).ok().flatten() {
        counter.fetch_add(1, Ordering::Relaxed);
    }
}

// SAFETY: forwards every call to the system allocator unchanged.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Allocations made by `f` on this thread.
fn allocations_in(f: impl FnOnce()) -> usize {
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    COUNTING.with(|c| c.set(Some(&ALLOCATIONS)));
    f();
    COUNTING.with(|c| c.set(None));
    ALLOCATIONS.load(Ordering::Relaxed) - before
}

/// The kinds of frame in the corpus.
#[derive(Debug, Clone, Copy)]
enum Kind {
    /// Uniform noise.
    Noise,
    /// A dark ellipse on an uneven background, with noise and salt-and-pepper speckles.
    Object,
    /// A very dark frame (mean near 0, many black pixels).
    Dark,
    /// One gray level everywhere (Otsu has no threshold).
    Flat,
    /// All black (the gain is undefined).
    Black,
    /// A few levels in large blocks (many ties in the histogram).
    Blocks,
}

fn frame(w: u32, h: u32, kind: Kind, seed: u64) -> GrayImage {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (cx, cy) = (rng.gen_range(0.0..w as f64), rng.gen_range(0.0..h as f64));
    let (ax, ay) = (
        rng.gen_range(0.5..(w as f64).max(1.0)),
        rng.gen_range(0.5..(h as f64).max(1.0)),
    );
    let level: u8 = rng.gen_range(1..=255);
    GrayImage::from_fn(w, h, |u, v| {
        let (x, y) = (u as f64, v as f64);
        let p = match kind {
            Kind::Noise => f64::from(rng.r#gen::<u8>()),
            Kind::Object => {
                let bg = 150.0 + 60.0 * (x / 37.0).sin() * (y / 23.0).cos();
                let inside = ((x - cx) / ax).powi(2) + ((y - cy) / ay).powi(2) <= 1.0;
                let base = if inside { 45.0 } else { bg };
                let speck = rng.gen_range(0..100);
                if speck == 0 {
                    0.0
                } else if speck == 1 {
                    255.0
                } else {
                    (base + rng.gen_range(-12.0..12.0)).clamp(0.0, 255.0)
                }
            }
            Kind::Dark => {
                if rng.gen_range(0..4) == 0 {
                    rng.gen_range(0.0..6.0)
                } else {
                    0.0
                }
            }
            Kind::Flat => f64::from(level),
            Kind::Black => 0.0,
            Kind::Blocks => f64::from(((u / 3 + v / 5) % 4) as u8 * 60 + level % 10),
        };
        Luma([p as u8])
    })
}

/// Every output of the fast path equals the reference's, errors included.
fn check(img: &GrayImage, params: Params, isa: Isa) -> Result<(), TestCaseError> {
    for closing in MorphScheme::ALL {
        check_with(img, params, isa, closing)?;
    }
    Ok(())
}

/// [`check`] with one closing scheme.
fn check_with(
    img: &GrayImage,
    params: Params,
    isa: Isa,
    closing: MorphScheme,
) -> Result<(), TestCaseError> {
    let mut fast = FastExtractor::with_params(params)
        .with_isa(isa)
        .expect("a supported instruction set")
        .with_closing(closing);
    prop_assert_eq!(fast.isa(), isa, "instruction set in use");
    let mut reference = ReferenceExtractor { params };
    let (f, r) = (fast.stages(img), reference.stages(img));
    match (&f, &r) {
        (Ok(f), Ok(r)) => {
            prop_assert_eq!(&f.closed, &r.closed, "closed image");
            prop_assert_eq!(&f.enhanced, &r.enhanced, "enhanced image");
            prop_assert_eq!(f.threshold, r.threshold, "threshold");
            prop_assert_eq!(&f.binary, &r.binary, "binary mask");
            prop_assert_eq!(&f.mask, &r.mask, "opened mask");
            prop_assert_eq!(&f.gain, &r.gain, "gain table");
        }
        _ => prop_assert_eq!(&f, &r, "errors"),
    }
    prop_assert_eq!(
        fast.extract(img),
        reference.extract(img),
        "threshold and moments"
    );
    Ok(())
}

fn kinds() -> impl Strategy<Value = Kind> {
    prop_oneof![
        Just(Kind::Noise),
        Just(Kind::Object),
        Just(Kind::Dark),
        Just(Kind::Flat),
        Just(Kind::Black),
        Just(Kind::Blocks),
    ]
}

/// Every instruction set this CPU supports.
fn isas() -> impl Strategy<Value = Isa> {
    proptest::sample::select(Isa::supported().collect::<Vec<_>>())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 160, ..ProptestConfig::default() })]

    /// Small and thin frames (1x1, 1xN, Nx1, sizes that are no multiple of 64), radii from 0 to
    /// beyond the frame.
    #[test]
    fn fast_equals_reference_on_small_frames(
        w in 1u32..=70, h in 1u32..=40, r in 0u32..=45, rs in 0u32..=6,
        kind in kinds(), light in any::<bool>(), seed in any::<u64>(), isa in isas(),
    ) {
        let polarity = if light { Polarity::Light } else { Polarity::Dark };
        check(&frame(w, h, kind, seed), Params { radius: r, speckle_radius: rs, polarity }, isa)?;
    }

    /// Frames up to 700 wide: rows of many vectors of every width (16, 32, 64 bytes) with
    /// remainders, and bit rows of many words.
    #[test]
    fn fast_equals_reference_on_wide_frames(
        w in 60u32..=700, h in 1u32..=16, r in 0u32..=20, rs in 0u32..=4,
        kind in kinds(), seed in any::<u64>(), isa in isas(),
    ) {
        let params = Params { radius: r, speckle_radius: rs, ..Params::default() };
        check(&frame(w, h, kind, seed), params, isa)?;
    }

    /// Degenerate shapes with large radii.
    #[test]
    fn fast_equals_reference_on_lines(
        n in 1u32..=200, vertical in any::<bool>(), r in 0u32..=220, rs in 0u32..=9,
        kind in kinds(), seed in any::<u64>(),
    ) {
        let (w, h) = if vertical { (1, n) } else { (n, 1) };
        check(&frame(w, h, kind, seed), Params { radius: r, speckle_radius: rs, ..Params::default() }, Isa::detect())?;
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    /// Frames cut into several column tiles and bands by the decomposed closing (tiles of at
    /// most 1024 columns, bands of 16 rows), widths no multiple of 64, heights around the band
    /// size and the disk's reach.
    #[test]
    fn fast_equals_reference_on_tiled_frames(
        w in 1000u32..=2200, h in 1u32..=45, r in 7u32..=12,
        kind in kinds(), seed in any::<u64>(),
    ) {
        let params = Params { radius: r, ..Params::default() };
        check(&frame(w, h, kind, seed), params, Isa::detect())?;
    }
}

/// Held-out camera-size frames with the thesis' parameters (r = 10, rs = 2).
#[test]
fn fast_equals_reference_on_held_out_640x480_frames() {
    for (seed, kind) in [(9001, Kind::Object), (9002, Kind::Noise)] {
        let img = frame(640, 480, kind, seed);
        for isa in Isa::supported() {
            check(&img, Params::default(), isa).unwrap();
        }
    }
}

/// Asking for an instruction set is an error exactly when the CPU lacks it (no silent downgrade).
#[test]
fn an_instruction_set_the_cpu_lacks_is_an_error() {
    for isa in Isa::ALL {
        let r = FastExtractor::with_params(Params::default()).with_isa(isa);
        match r {
            Ok(f) => {
                assert!(isa.is_supported(), "{isa:?} accepted but not supported");
                assert_eq!(f.isa(), isa);
            }
            Err(e) => {
                assert!(!isa.is_supported(), "{isa:?} refused but supported");
                assert!(e.to_string().contains(isa.name()), "{e}");
            }
        }
    }
}

/// Each target offers only its own sets: on aarch64 the baseline and NEON (the default), none of
/// x86_64's; on x86_64 never NEON, which is refused like any set the CPU lacks.
#[test]
fn each_target_offers_only_its_own_instruction_sets() {
    for isa in Isa::ALL {
        assert_eq!(Isa::from_name(isa.name()), Some(isa));
    }
    let supported: Vec<Isa> = Isa::supported().collect();
    assert_eq!(supported.first(), Some(&Isa::Baseline));
    assert!(supported.contains(&Isa::detect()));
    #[cfg(target_arch = "aarch64")]
    {
        assert_eq!(supported, [Isa::Baseline, Isa::Neon]);
        assert_eq!(Isa::detect(), Isa::Neon);
        assert_eq!(
            FastExtractor::with_params(Params::default()).isa(),
            Isa::Neon
        );
    }
    #[cfg(target_arch = "x86_64")]
    {
        assert!(!supported.contains(&Isa::Neon));
        let e = FastExtractor::with_params(Params::default())
            .with_isa(Isa::Neon)
            .unwrap_err();
        assert_eq!(e.0, Isa::Neon);
        assert!(e.to_string().contains("neon"), "{e}");
    }
    #[cfg(not(any(target_arch = "x86_64", target_arch = "aarch64")))]
    assert_eq!(supported, [Isa::Baseline]);
}

#[test]
fn steady_state_frames_allocate_nothing() {
    let (a, b) = (
        frame(640, 480, Kind::Object, 1),
        frame(640, 480, Kind::Object, 2),
    );
    let mut fast = FastExtractor::new(640, 480, Params::default());
    fast.extract(&a).unwrap();
    let n = allocations_in(|| {
        for img in [&a, &b, &a] {
            fast.extract(img).unwrap();
        }
    });
    assert_eq!(n, 0, "allocations in three steady-state frames");

    let opened = ibvs::backend::open(ibvs::backend::BackendKind::Cpu, Params::default()).unwrap();
    let mut proc = FrameProcessor::new(opened.extractor, 640, 480).unwrap();
    proc.process_pixels(a.as_raw()).unwrap();
    let mut obs = None;
    let n = allocations_in(|| {
        proc.frame_mut().copy_from_slice(b.as_raw());
        obs = Some(proc.process());
    });
    assert_eq!(n, 0, "allocations of the frame processor in steady state");
    let reference = ReferenceExtractor {
        params: Params::default(),
    }
    .extract(&b);
    assert_eq!(obs.unwrap().unwrap().moments, reference.unwrap().moments);
}

#[test]
fn a_frame_of_another_size_is_processed_after_resizing() {
    let mut fast = FastExtractor::new(32, 24, Params::default());
    let img = frame(50, 17, Kind::Object, 5);
    assert_eq!(
        fast.extract(&img),
        ReferenceExtractor {
            params: Params::default()
        }
        .extract(&img)
    );
    assert_eq!(
        fast.extract_pixels(50, 17, &img.as_raw()[1..]),
        Err(vision::VisionError::SizeMismatch {
            width: 50,
            height: 17,
            expected: 850,
            got: 849
        })
    );
}

#[test]
fn huge_radii_equal_the_reference_without_a_huge_table() {
    // A radius far beyond the frame covers it from every pixel: same result, bounded memory.
    let img = frame(13, 7, Kind::Object, 7);
    for radius in [19, 20, 1_000, u32::MAX] {
        for speckle_radius in [0, 2, u32::MAX] {
            let params = Params {
                radius,
                speckle_radius,
                ..Params::default()
            };
            check(&img, params, Isa::Baseline).unwrap();
        }
    }
}

/// A pool's observations come back in frame order and equal one processor's, frame for frame.
#[test]
fn a_frame_pool_gives_the_processor_observations_in_frame_order() {
    use ibvs::frames::FramePool;
    use std::num::NonZeroUsize;
    let (w, h) = (96u32, 64u32);
    let frames: Vec<GrayImage> = (0..30)
        .map(|i| {
            let kind = [Kind::Object, Kind::Object, Kind::Noise, Kind::Black][i % 4];
            frame(w, h, kind, 100 + i as u64)
        })
        .collect();
    let opened = ibvs::backend::open(ibvs::backend::BackendKind::Cpu, Params::default()).unwrap();
    let mut proc = FrameProcessor::new(opened.extractor, w, h).unwrap();
    let expected: Vec<_> = frames
        .iter()
        .map(|f| proc.process_pixels(f.as_raw()))
        .collect();
    for threads in [1, 2, 5] {
        let make = || -> Result<Box<dyn FeatureExtractor>, vision::VisionError> {
            Ok(Box::new(FastExtractor::with_params(Params::default())))
        };
        let mut pool = FramePool::new(NonZeroUsize::new(threads).unwrap(), w, h, make).unwrap();
        assert_eq!(pool.threads(), threads);
        // Twice: the pool stays usable after a run.
        for _ in 0..2 {
            let mut next = 0;
            let mut got = Vec::new();
            let n = pool
                .run(
                    |buf| {
                        let Some(f) = frames.get(next) else {
                            return Ok(false);
                        };
                        buf.copy_from_slice(f.as_raw());
                        next += 1;
                        Ok::<_, ()>(true)
                    },
                    |index, obs| {
                        got.push((index, obs));
                        Ok(true)
                    },
                )
                .unwrap();
            assert_eq!(n, frames.len() as u64);
            let indices: Vec<u64> = got.iter().map(|g| g.0).collect();
            assert_eq!(indices, (0..frames.len() as u64).collect::<Vec<_>>());
            let obs: Vec<_> = got.into_iter().map(|g| g.1).collect();
            assert_eq!(obs, expected, "{threads} threads");
        }
    }
}

/// A failed read ends the run after the frames before it; a stop from `emit` ends it at once.
#[test]
fn a_frame_pool_stops_cleanly_on_a_read_error_and_on_request() {
    use ibvs::frames::FramePool;
    use std::num::NonZeroUsize;
    let img = frame(40, 30, Kind::Object, 3);
    let make = || -> Result<Box<dyn FeatureExtractor>, vision::VisionError> {
        Ok(Box::new(FastExtractor::with_params(Params::default())))
    };
    let mut pool = FramePool::new(NonZeroUsize::new(3).unwrap(), 40, 30, make).unwrap();
    let mut next = 0;
    let mut emitted = Vec::new();
    let r = pool.run(
        |buf| {
            if next == 7 {
                return Err("disk on fire");
            }
            buf.copy_from_slice(img.as_raw());
            next += 1;
            Ok(true)
        },
        |index, _| {
            emitted.push(index);
            Ok(true)
        },
    );
    assert_eq!(r, Err("disk on fire"));
    assert_eq!(emitted, (0..7).collect::<Vec<u64>>());
    let mut emitted = Vec::new();
    let r = pool.run(
        |buf| {
            buf.copy_from_slice(img.as_raw());
            Ok::<_, ()>(true)
        },
        |index, _| {
            emitted.push(index);
            Ok(index < 4)
        },
    );
    assert_eq!(r, Ok(5));
    assert_eq!(emitted, (0..5).collect::<Vec<u64>>());
    // A bad size is refused up front.
    assert!(matches!(
        FramePool::new(NonZeroUsize::MIN, 0, 30, make),
        Err(vision::VisionError::EmptyImage { .. })
    ));
}

/// A pool of two fast-path workers for 640x480 frames.
fn vga_pool() -> ibvs::frames::FramePool {
    let make = || -> Result<Box<dyn FeatureExtractor>, vision::VisionError> {
        Ok(Box::new(FastExtractor::new(640, 480, Params::default())))
    };
    let two = std::num::NonZeroUsize::new(2).unwrap();
    ibvs::frames::FramePool::new(two, 640, 480, make).unwrap()
}

/// In steady state a pool allocates nothing per frame on the calling thread (the counter sees
/// only this thread; the workers run the fast path, whose frames allocate nothing, above).
#[test]
fn a_frame_pool_allocates_nothing_per_frame_in_steady_state() {
    let img = frame(640, 480, Kind::Object, 11);
    let mut pool = vga_pool();
    let mut run = |frames: usize| {
        let mut left = frames;
        pool.run(
            |buf| {
                if left == 0 {
                    return Ok(false);
                }
                buf.copy_from_slice(img.as_raw());
                left -= 1;
                Ok::<_, ()>(true)
            },
            |_, obs| Ok(obs.is_ok()),
        )
        .unwrap()
    };
    // Warm-up: every buffer and channel slot used once.
    assert_eq!(run(12), 12);
    let n = allocations_in(|| assert_eq!(run(24), 24));
    assert_eq!(n, 0, "allocations on the calling thread over 24 frames");
}

#[test]
fn a_frame_pool_whose_workers_read_allocates_nothing_per_frame_on_any_thread() {
    use ibvs::frames::{FrameReader, StreamFormat};
    let img = frame(640, 480, Kind::Object, 12);
    let mut pool = vga_pool();
    let data: std::sync::Arc<[u8]> = img.as_raw().repeat(48).into();
    // Allocations of a run over `frames` frames, on the calling thread and the workers.
    let mut run = |frames: u64| {
        let input = std::io::Cursor::new(data.clone());
        let input = std::io::Read::take(input, frames * img.as_raw().len() as u64);
        let input = std::io::BufReader::new(input);
        let mut reader = FrameReader::new(input, StreamFormat::Gray8, 640, 480, "data");
        let before = POOL_ALLOCATIONS.load(Ordering::SeqCst);
        COUNTING.with(|c| c.set(Some(&POOL_ALLOCATIONS)));
        let n = pool.run_in_workers(
            move |buf| {
                // Every worker counts its allocations from its first read on.
                COUNTING.with(|c| c.set(Some(&POOL_ALLOCATIONS)));
                reader.read_into(buf).map_err(|e| e.to_string())
            },
            |_, obs| Ok(obs.is_ok()),
        );
        COUNTING.with(|c| c.set(None));
        assert_eq!(n, Ok(frames));
        POOL_ALLOCATIONS.load(Ordering::SeqCst) - before
    };
    // Warm-up: every worker has read and processed frames, every channel slot used once.
    run(24);
    assert_no_allocation_per_frame(run);
}

/// A run's shared state is allocated once and its frames allocate nothing, on any thread:
/// runs over 24 and 48 frames allocate the same, at most once. A worker's first wait on a
/// channel, which may come in any run, allocates once in that thread's life; so a pair of
/// runs is measured again, up to three times, before the difference counts.
fn assert_no_allocation_per_frame(mut run: impl FnMut(u64) -> usize) {
    let mut pairs = Vec::new();
    for _ in 0..3 {
        let (short, long) = (run(24), run(48));
        pairs.push((short, long));
        if short == long && short <= 1 {
            return;
        }
    }
    panic!("allocations over runs of 24 and 48 frames, three pairs: {pairs:?}");
}

#[test]
fn a_frame_pool_reading_a_file_by_position_allocates_nothing_per_frame_on_any_thread() {
    use ibvs::frames::FrameFile;
    use std::io::Write;
    let img = frame(640, 480, Kind::Object, 12);
    let mut pool = vga_pool();
    let mut file = tempfile::tempfile().unwrap();
    file.write_all(&img.as_raw().repeat(48)).unwrap();
    std::io::Seek::rewind(&mut file).unwrap();
    let file = std::sync::Arc::new(FrameFile::new(file, 640, 480, "frames").unwrap().unwrap());
    // Allocations of a run over the first `frames` frames, on the calling thread and the
    // workers.
    let mut run = |frames: u64| {
        let file = file.clone();
        let before = FILE_POOL_ALLOCATIONS.load(Ordering::SeqCst);
        COUNTING.with(|c| c.set(Some(&FILE_POOL_ALLOCATIONS)));
        let n = pool.run_indexed(
            move |index, buf| {
                // Every worker counts its allocations from its first read on.
                COUNTING.with(|c| c.set(Some(&FILE_POOL_ALLOCATIONS)));
                if index == frames {
                    return Ok(false);
                }
                file.read_at(index, buf).map_err(|e| e.to_string())
            },
            |_, obs| Ok(obs.is_ok()),
        );
        COUNTING.with(|c| c.set(None));
        assert_eq!(n, Ok(frames));
        FILE_POOL_ALLOCATIONS.load(Ordering::SeqCst) - before
    };
    run(24);
    assert_no_allocation_per_frame(run);
}
