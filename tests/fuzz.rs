//! Fuzzing, proptest-driven and time-bounded: inputs mutated from the repository's own test data
//! (scenarios/, robots/, tests/data/) go through the image decoder into the front end, the
//! scenario parser and check, the URDF loader and kinematics, and the stream frame reader.
//! Nothing may panic, and what is accepted must be usable.
//!
//! Each target runs for `IBVS_FUZZ_SECS` seconds (default 2; CI runs 20 per target), in rounds
//! of 64 cases with seeds derived from `IBVS_FUZZ_SEED` (default 0) and the round number, so a
//! failure is reproducible: proptest shrinks it and the panic names the round. A crash found
//! here becomes a regression test at the end of this file. A longer run by hand:
//! `IBVS_FUZZ_SECS=600 IBVS_FUZZ_SEED=7 cargo test --release --test fuzz -- --nocapture
//! --test-threads 1` (docs/limits.md records one).

use ibvs::fast::FastExtractor;
use ibvs::frames::{FrameReader, StreamFormat};
use ibvs::robot::UrdfTree;
use ibvs::sim::Scenario;
use ibvs::vision::{FeatureExtractor, MemoryBudget, Params, ReferenceExtractor, decode_gray};
use image::GrayImage;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestCaseError, TestRng, TestRunner};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// One edit of a seed input; positions wrap around its length.
#[derive(Debug, Clone)]
enum Mutation {
    Flip {
        at: usize,
        bit: u8,
    },
    Set {
        at: usize,
        byte: u8,
    },
    Insert {
        at: usize,
        bytes: Vec<u8>,
    },
    Delete {
        at: usize,
        len: usize,
    },
    Repeat {
        at: usize,
        len: usize,
        times: u8,
    },
    Truncate {
        at: usize,
    },
    /// The number at or after `at` replaced by an extreme one.
    Number {
        at: usize,
        with: usize,
    },
}

/// Numbers that break arithmetic: overflow, zero, negative, non-finite, huge sizes.
const EXTREMES: [&str; 12] = [
    "0",
    "-1",
    "1e308",
    "-1e308",
    "1e-320",
    "nan",
    "inf",
    "4294967295",
    "4294967296",
    "18446744073709551616",
    "32768",
    "100000",
];

fn mutation() -> impl Strategy<Value = Mutation> {
    let at = any::<usize>();
    prop_oneof![
        (at, 0u8..8).prop_map(|(at, bit)| Mutation::Flip { at, bit }),
        (at, any::<u8>()).prop_map(|(at, byte)| Mutation::Set { at, byte }),
        (at, proptest::collection::vec(any::<u8>(), 1..16))
            .prop_map(|(at, bytes)| Mutation::Insert { at, bytes }),
        (at, 1usize..64).prop_map(|(at, len)| Mutation::Delete { at, len }),
        (at, 1usize..64, 2u8..16).prop_map(|(at, len, times)| Mutation::Repeat { at, len, times }),
        at.prop_map(|at| Mutation::Truncate { at }),
        (at, 0..EXTREMES.len()).prop_map(|(at, with)| Mutation::Number { at, with }),
    ]
}

/// A seed from `corpus` and up to 8 edits of it.
fn mutated(corpus: usize) -> impl Strategy<Value = (usize, Vec<Mutation>)> {
    (0..corpus, proptest::collection::vec(mutation(), 0..8))
}

fn apply(seed: &[u8], edits: &[Mutation]) -> Vec<u8> {
    let mut b = seed.to_vec();
    for m in edits {
        let n = b.len().max(1);
        match m {
            Mutation::Flip { at, bit } => {
                if !b.is_empty() {
                    b[at % n] ^= 1 << bit;
                }
            }
            Mutation::Set { at, byte } => {
                if !b.is_empty() {
                    b[at % n] = *byte;
                }
            }
            Mutation::Insert { at, bytes } => {
                let at = at % (b.len() + 1);
                b.splice(at..at, bytes.iter().copied());
            }
            Mutation::Delete { at, len } => {
                let at = at % n;
                let end = (at + len).min(b.len());
                b.drain(at.min(end)..end);
            }
            Mutation::Repeat { at, len, times } => {
                let at = at % n;
                let end = (at + len).min(b.len());
                let piece = b[at.min(end)..end].to_vec();
                for _ in 1..*times {
                    b.splice(end..end, piece.iter().copied());
                }
            }
            Mutation::Truncate { at } => b.truncate(at % n),
            Mutation::Number { at, with } => {
                let start = at % n;
                if let Some(off) = b[start.min(b.len())..]
                    .iter()
                    .position(|c| c.is_ascii_digit())
                {
                    let s = start + off;
                    let e = s + b[s..]
                        .iter()
                        .take_while(|c| c.is_ascii_digit() || **c == b'.')
                        .count();
                    b.splice(s..e, EXTREMES[*with].bytes());
                }
            }
        }
    }
    b
}

/// Runs `target` on mutated seeds for `IBVS_FUZZ_SECS` seconds; panics with the shrunk input
/// of a failure. Returns the number of executions.
fn fuzz(name: &str, corpus: &[Vec<u8>], target: impl Fn(&[u8]) -> Result<(), TestCaseError>) {
    let secs: f64 = std::env::var("IBVS_FUZZ_SECS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(2.0);
    let base: u64 = std::env::var("IBVS_FUZZ_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0);
    let start = Instant::now();
    let deadline = start + Duration::from_secs_f64(secs);
    let execs = AtomicU64::new(0);
    let strategy = mutated(corpus.len());
    let mut round = 0u64;
    // Every seed once, unmutated, first.
    for seed in corpus {
        target(seed).unwrap_or_else(|e| panic!("fuzz {name}: a seed fails: {e}"));
    }
    while round == 0 || Instant::now() < deadline {
        let mut key = [0u8; 32];
        key[..8].copy_from_slice(&base.to_le_bytes());
        key[8..16].copy_from_slice(&round.to_le_bytes());
        key[16..16 + name.len().min(16)].copy_from_slice(&name.as_bytes()[..name.len().min(16)]);
        let config = Config {
            cases: 64,
            failure_persistence: None,
            max_shrink_iters: 2000,
            ..Config::default()
        };
        let mut runner =
            TestRunner::new_with_rng(config, TestRng::from_seed(RngAlgorithm::ChaCha, &key));
        let result = runner.run(&strategy, |(seed, edits)| {
            execs.fetch_add(1, Ordering::Relaxed);
            target(&apply(&corpus[seed], &edits))
        });
        if let Err(e) = result {
            panic!("fuzz {name}: round {round} (IBVS_FUZZ_SEED={base}): {e}");
        }
        round += 1;
    }
    eprintln!(
        "fuzz {name}: {} executions in {:.1} s ({round} rounds, seed {base}), no failure",
        execs.load(Ordering::Relaxed),
        start.elapsed().as_secs_f64()
    );
}

fn read(path: &str) -> Vec<u8> {
    std::fs::read(format!("{ROOT}/{path}")).unwrap_or_else(|e| panic!("{path}: {e}"))
}

/// The sample frame, cropped small, in every format the loader reads, and whole as PNG.
fn image_corpus() -> Vec<Vec<u8>> {
    let png = read("tests/data/sample_frame.png");
    let full = image::load_from_memory(&png).unwrap().to_luma8();
    let small: GrayImage = image::imageops::crop_imm(&full, 280, 200, 96, 72).to_image();
    let mut corpus = vec![png];
    for format in [
        image::ImageFormat::Png,
        image::ImageFormat::Pnm,
        image::ImageFormat::Bmp,
        image::ImageFormat::Jpeg,
        image::ImageFormat::Tiff,
    ] {
        let mut bytes = std::io::Cursor::new(Vec::new());
        small.write_to(&mut bytes, format).unwrap();
        corpus.push(bytes.into_inner());
    }
    let rgb = image::DynamicImage::ImageLuma8(small).to_rgb8();
    let mut bytes = std::io::Cursor::new(Vec::new());
    rgb.write_to(&mut bytes, image::ImageFormat::Png).unwrap();
    corpus.push(bytes.into_inner());
    corpus
}

/// Image bytes -> decoder -> front end: a decoded frame goes through the fast CPU path, and on
/// small frames it must agree with the reference exactly.
#[test]
fn fuzz_image_decoding_into_the_front_end() {
    let corpus = image_corpus();
    // A small budget: a header that announces a huge frame is refused before decoding.
    let budget = MemoryBudget::new(8 << 20);
    let params = Params::default();
    fuzz("image", &corpus, |bytes| {
        let Ok(frame) = decode_gray(bytes, "fuzz", budget) else {
            return Ok(());
        };
        let fast = FastExtractor::with_params(params).extract(&frame);
        if frame.len() <= 96 * 72 {
            let reference = ReferenceExtractor { params }.extract(&frame);
            prop_assert_eq!(&fast, &reference);
        }
        if let Ok(r) = fast {
            prop_assert!(r.moments.area() <= frame.len() as u64);
        }
        Ok(())
    });
}

/// Scenario TOML -> parse -> the whole check (robot, IK, teaching, first frame).
#[test]
fn fuzz_scenario_toml() {
    let mut corpus: Vec<Vec<u8>> = std::fs::read_dir(format!("{ROOT}/scenarios"))
        .unwrap()
        .map(|e| std::fs::read(e.unwrap().path()).unwrap())
        .collect();
    corpus.sort();
    fuzz("scenario", &corpus, |bytes| {
        let Ok(text) = std::str::from_utf8(bytes) else {
            return Ok(());
        };
        let Ok(sc) = Scenario::from_toml_str(text, "fuzz") else {
            return Ok(());
        };
        let mut front = FastExtractor::with_params(sc.vision);
        let _ = ibvs::sim::run::check(&sc, &mut front);
        Ok(())
    });
}

/// URDF text -> tree -> every chain from the root to a leaf -> forward kinematics.
#[test]
fn fuzz_urdf_loading() {
    let corpus = vec![
        read("robots/motoman_upj.urdf"),
        read("tests/data/tilted_arm.urdf"),
    ];
    fuzz("urdf", &corpus, |bytes| {
        let Ok(text) = std::str::from_utf8(bytes) else {
            return Ok(());
        };
        let Ok(tree) = UrdfTree::from_str_named(text, "fuzz") else {
            return Ok(());
        };
        let _ = tree.all_joints();
        for leaf in tree.leaves() {
            let Ok(chain) = tree.chain(tree.root(), leaf) else {
                continue;
            };
            let q = vec![0.0; chain.dof()];
            if let Ok(k) = chain.fk_with_jacobians(&q) {
                prop_assert_eq!(k.jacobian.ncols(), chain.dof());
            }
        }
        Ok(())
    });
}

/// Stream bytes -> frame reader, PGM and raw: whatever the header says, no more frames come
/// out than the bytes hold, and nothing larger than the declared frame is allocated.
#[test]
fn fuzz_stream_frame_reader() {
    let full = image::load_from_memory(&read("tests/data/sample_frame.png"))
        .unwrap()
        .to_luma8();
    let (w, h) = (24u32, 16u32);
    let small: GrayImage = image::imageops::crop_imm(&full, 300, 220, w, h).to_image();
    let mut pgm = Vec::new();
    for k in 0..3 {
        pgm.extend_from_slice(format!("P5\n# frame {k}\n{w} {h}\n255\n").as_bytes());
        pgm.extend_from_slice(small.as_raw());
    }
    let raw: Vec<u8> = small.as_raw().repeat(3);
    let corpus = vec![pgm, raw];
    fuzz("stream", &corpus, |bytes| {
        for format in [StreamFormat::Pgm, StreamFormat::Gray8] {
            let mut reader = FrameReader::new(bytes, format, w, h, "fuzz");
            let mut frame = vec![0u8; (w * h) as usize];
            while let Ok(true) = reader.read_into(&mut frame) {}
            prop_assert!(reader.frames_read() * u64::from(w * h) <= bytes.len() as u64);
        }
        Ok(())
    });
}
