//! Hostile inputs against the binary: every one ends in a clear error that names the limit or
//! the option at fault, quickly, with no panic and no crash, and nothing too large is allocated
//! or read first (the memory budget is set small through `IBVS_MEMORY_BUDGET` so that the
//! tests stay light).

use std::io::{Read, Write};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");
const SAMPLE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/sample_frame.png");
const UPJ: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/robots/motoman_upj.urdf");

/// What a run of the binary gave.
struct Ran {
    code: Option<i32>,
    stdout: String,
    stderr: String,
    secs: f64,
}

impl Ran {
    /// Failed with exit status 1 or 2 (an error, not a crash) and said `text` on stderr.
    fn refused_with(&self, text: &str) {
        assert!(
            matches!(self.code, Some(1 | 2)),
            "exit {:?}, stderr: {}",
            self.code,
            self.stderr
        );
        assert!(!self.stderr.contains("panicked"), "{}", self.stderr);
        assert!(
            self.stderr.contains(text),
            "expected {text:?} in stderr: {}",
            self.stderr
        );
        let errors = self
            .stderr
            .lines()
            .filter(|l| l.starts_with("error"))
            .count();
        assert_eq!(errors, 1, "{}", self.stderr);
    }
}

/// Runs `ibvs args` with `env`, `stdin` as its input, killed after `limit` (then `code` is
/// `None`).
fn ibvs(args: &[&str], env: &[(&str, &str)], stdin: &[u8], limit: Duration) -> Ran {
    let mut child = Command::new(env!("CARGO_BIN_EXE_ibvs"))
        .args(args)
        .envs(env.iter().copied())
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut input = child.stdin.take().unwrap();
    let data = stdin.to_vec();
    let writer = std::thread::spawn(move || {
        let _ = input.write_all(&data);
    });
    // Both outputs are drained while the command runs, so that a full pipe cannot stall it.
    let drain = |mut pipe: Box<dyn std::io::Read + Send>| {
        std::thread::spawn(move || {
            let mut bytes = Vec::new();
            let _ = pipe.read_to_end(&mut bytes);
            String::from_utf8_lossy(&bytes).into_owned()
        })
    };
    let stdout = drain(Box::new(child.stdout.take().unwrap()));
    let stderr = drain(Box::new(child.stderr.take().unwrap()));
    let start = Instant::now();
    let code = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status.code();
        }
        if start.elapsed() > limit {
            child.kill().unwrap();
            child.wait().unwrap();
            break None;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let secs = start.elapsed().as_secs_f64();
    let _ = writer.join();
    Ran {
        code,
        stdout: stdout.join().unwrap(),
        stderr: stderr
            .join()
            .unwrap()
            .lines()
            .filter(|l| !l.starts_with("note:") && !l.contains("using the CPU"))
            .collect::<Vec<_>>()
            .join("\n"),
        secs,
    }
}

fn quick(args: &[&str]) -> Ran {
    ibvs(args, &[], b"", Duration::from_secs(20))
}

fn with_budget(budget: &str, args: &[&str]) -> Ran {
    ibvs(
        args,
        &[("IBVS_MEMORY_BUDGET", budget)],
        b"",
        Duration::from_secs(20),
    )
}

#[test]
fn bench_sizes_are_checked_before_any_frame_is_made() {
    // "capacity overflow", exit 101, before.
    quick(&[
        "bench",
        "--backend",
        "cpu",
        "--size",
        "4294967295x4294967295",
    ])
    .refused_with("at most 32768 pixels per side");
    // 20 frames of 2000x2000 and the front end's copies are above a 16 MiB budget: refused
    // at once rather than built.
    let r = with_budget("16M", &["bench", "--backend", "cpu", "--size", "2000x2000"]);
    r.refused_with("above the memory budget of 16777216 bytes");
    assert!(
        r.stderr.contains("--size 2000x2000 with --frames 20"),
        "{}",
        r.stderr
    );
}

#[test]
fn features_refuses_a_device_unread() {
    // `features /dev/zero` read forever before; then it was read up to the budget.
    let r = quick(&["features", "/dev/zero"]);
    r.refused_with("/dev/zero: cannot read the file: is a character device, not a regular file");
    assert!(r.secs < 10.0);
}

#[test]
fn an_image_file_larger_than_the_budget_is_refused_unread() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("huge.pgm");
    let f = std::fs::File::create(&path).unwrap();
    // A sparse file: 8 MiB long, nothing on the disk.
    f.set_len(8 << 20).unwrap();
    drop(f);
    with_budget("4M", &["features", path.to_str().unwrap()])
        .refused_with("the file has 8388608 bytes, above the limit of 4194304 bytes");
}

/// The CRC-32 of a PNG chunk's type and data.
fn crc(bytes: &[u8]) -> u32 {
    let mut c = 0xffff_ffffu32;
    for &b in bytes {
        c ^= u32::from(b);
        for _ in 0..8 {
            c = if c & 1 != 0 {
                0xedb8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
        }
    }
    !c
}

/// A PNG that is only a header announcing `width x height` gray pixels.
fn png_header(width: u32, height: u32) -> Vec<u8> {
    let mut ihdr = b"IHDR".to_vec();
    ihdr.extend_from_slice(&width.to_be_bytes());
    ihdr.extend_from_slice(&height.to_be_bytes());
    ihdr.extend_from_slice(&[8, 0, 0, 0, 0]);
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    png.extend_from_slice(&13u32.to_be_bytes());
    png.extend_from_slice(&ihdr);
    png.extend_from_slice(&crc(&ihdr).to_be_bytes());
    // The start of the pixel data, so that the decoder has read the whole header.
    let idat = b"IDAT\x78\x9c";
    png.extend_from_slice(&2u32.to_be_bytes());
    png.extend_from_slice(idat);
    png.extend_from_slice(&crc(idat).to_be_bytes());
    png
}

#[test]
fn a_frame_above_the_budget_is_refused_from_its_header() {
    let dir = tempfile::tempdir().unwrap();
    // 32768x16000 (a 2.5 MB PNG of that size took 3.8 GB in `preprocess`): with the default
    // 1 GiB budget the header alone is enough to refuse it, naming the file and the limit.
    let path = dir.path().join("wide.png");
    std::fs::write(&path, png_header(32768, 16000)).unwrap();
    let p = path.to_str().unwrap();
    let out = dir.path().join("out");
    let want = "wide.png: a 32768x16000 frame needs 4718592000 bytes here (9 buffers of its size), above the memory budget of 1073741824 bytes";
    quick(&["features", p]).refused_with(want);
    quick(&["preprocess", p, "--out", out.to_str().unwrap()]).refused_with(want);
    assert!(!out.exists());
    // The sample frame (640x480) does not fit 1 MiB with its copies; it fits the default.
    with_budget("1M", &["features", SAMPLE])
        .refused_with("a 640x480 frame needs 2764800 bytes here");
    assert_eq!(quick(&["features", SAMPLE]).code, Some(0));
    with_budget("lots", &["features", SAMPLE]).refused_with("IBVS_MEMORY_BUDGET=\"lots\"");
}

#[test]
fn a_closing_radius_beyond_the_limit_is_named_as_such() {
    // Reported as "a single gray level" before.
    quick(&["features", SAMPLE, "--radius", "1000000000"])
        .refused_with("the closing radius r 1000000000 is above the limit of 1024 pixels");
}

#[test]
fn an_extreme_focal_length_is_blamed_on_focal() {
    // Blamed on --ref-area before.
    let r = quick(&["features", SAMPLE, "--focal", "1e308", "--depth", "1"]);
    r.refused_with("--focal 1e308: the normalized moments");
    assert!(!r.stderr.contains("--ref-area"), "{}", r.stderr);
}

#[test]
fn forward_kinematics_refuses_non_finite_results() {
    // Printed `null` everywhere with exit 0 before.
    let r = quick(&[
        "robot",
        "fk",
        "--urdf",
        UPJ,
        "--tip",
        "tool0",
        "--joints",
        "1e300,0,0,0,0,0",
    ]);
    r.refused_with("--joints: the tip pose is not finite");
    assert!(r.stdout.is_empty(), "{}", r.stdout);
}

fn write(dir: &Path, name: &str, text: &str) -> String {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path.to_str().unwrap().to_string()
}

#[test]
fn deeply_nested_urdf_is_refused_before_parsing() {
    // Overflowed the stack (exit 134) in `robot info` and `run` before.
    let dir = tempfile::tempdir().unwrap();
    let n = 30_000;
    let xml = format!(
        r#"<robot name="x"><link name="a"/>{}{}</robot>"#,
        "<g>".repeat(n),
        "</g>".repeat(n)
    );
    let urdf = write(dir.path(), "nested.urdf", &xml);
    quick(&["robot", "info", "--urdf", &urdf])
        .refused_with("nested.urdf: XML nesting depth 101 is above the limit of 100");
    let task1 = std::fs::read_to_string(format!("{ROOT}/scenarios/task1.toml")).unwrap();
    let sc = write(
        dir.path(),
        "nested.toml",
        &task1.replace("builtin:motoman_upj", "nested.urdf"),
    );
    let out = dir.path().join("out");
    // The URDF file is named, not `<string>`.
    quick(&["run", &sc, "--out", out.to_str().unwrap()])
        .refused_with("nested.urdf: XML nesting depth 101 is above the limit of 100");
    assert!(!out.exists());
    quick(&["scenario", "check", &sc]).refused_with("nested.urdf: XML nesting depth");
}

#[test]
fn a_long_urdf_chain_loads_in_linear_time() {
    // 20,000 joints took 10.8 s of CPU in a release build (quadratic); now about 0.5 s.
    let dir = tempfile::tempdir().unwrap();
    let mut xml = String::from(r#"<robot name="c"><link name="l0"/>"#);
    for i in 0..20_000 {
        xml += &format!(
            r#"<link name="l{}"/><joint name="j{i}" type="revolute"><parent link="l{i}"/><child link="l{}"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" velocity="1"/></joint>"#,
            i + 1,
            i + 1
        );
    }
    xml += "</robot>";
    let urdf = write(dir.path(), "chain.urdf", &xml);
    let r = quick(&["robot", "info", "--urdf", &urdf, "--tip", "l20000"]);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    assert!(r.secs < 5.0, "{} s", r.secs);
}

#[test]
fn endless_inputs_stop_at_their_limits() {
    // A scenario file read from /dev/zero never ended before.
    let r = quick(&["scenario", "check", "/dev/zero"]);
    r.refused_with("is a character device, not a regular file");
    // A PGM comment that never ends: the header limit, not the end of the input, stops it.
    let mut data = b"P5\n#".to_vec();
    data.resize(16 << 20, b'x');
    let r = ibvs(
        &[
            "stream",
            "--format",
            "pgm",
            "--width",
            "8",
            "--height",
            "8",
            "--backend",
            "cpu",
        ],
        &[],
        &data,
        Duration::from_secs(20),
    );
    r.refused_with("the PGM header is longer than 4096 bytes");
}

#[test]
fn stream_frames_and_threads_fit_the_budget() {
    let args = |threads: &'static str| {
        [
            "stream",
            "--width",
            "2000",
            "--height",
            "2000",
            "--backend",
            "cpu",
            "--threads",
            threads,
        ]
    };
    // One thread's buffers already exceed 16 MiB: refused before any is allocated.
    with_budget("16M", &args("1"))
        .refused_with("--width/--height: a 2000x2000 frame needs 44000000 bytes here");
    with_budget("128M", &args("8")).refused_with("--threads 8: a 2000x2000 frame");
    // Thread counts are limited too (100,000 threads aborted the process, exit 134).
    with_budget("1G", &args("100000")).refused_with("--threads 100000: at most 256 threads");
    let r = with_budget("128M", &args("2"));
    assert_eq!(r.code, Some(0), "{}", r.stderr);
}

/// A run holds the front end's copies of a camera frame and the pictures it keeps: a camera
/// whose run would not fit the budget is refused by `scenario check` and by `run` before
/// anything is made, and a budget that fits lets the same scenario through the check.
#[test]
fn a_camera_whose_run_exceeds_the_budget_is_refused_at_set_up() {
    let dir = tempfile::tempdir().unwrap();
    let task1 =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/task1.toml"))
            .unwrap();
    let big = task1.replacen(
        "width = 640\nheight = 480",
        "width = 8192\nheight = 8192",
        1,
    );
    assert_ne!(big, task1);
    let big = write(dir.path(), "big.toml", &big);
    let out = dir.path().join("out");
    let out = out.to_str().unwrap();
    quick(&["scenario", "check", &big])
        .refused_with("a 8192x8192 camera does not fit the memory budget");
    quick(&["run", &big, "--out", out])
        .refused_with("a 8192x8192 camera does not fit the memory budget");
    assert!(!dir.path().join("out").exists());
    // 640x480 frames times the copies a run holds: about 41 MB.
    with_budget("32M", &["scenario", "check", "task1"])
        .refused_with("does not fit the memory budget");
    let ok = with_budget("64M", &["scenario", "check", "task1"]);
    assert_eq!(ok.code, Some(0), "{}", ok.stderr);
}
