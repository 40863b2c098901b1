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

/// Makes a FIFO (named pipe) at `path`.
fn mkfifo(path: &Path) {
    let made = Command::new("mkfifo").arg(path).status().unwrap();
    assert!(made.success());
}

#[test]
fn fifos_named_as_inputs_are_refused_by_kind_without_blocking() {
    // Before: each of these blocked until a writer came (forever).
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("pipe");
    mkfifo(&fifo);
    let f = fifo.to_str().unwrap();
    let want = "is a FIFO (named pipe), not a regular file; it was not read";
    let out = dir.path().join("out");
    let o = out.to_str().unwrap();
    for args in [
        vec!["features", f],
        vec!["preprocess", f, "--out", o],
        vec!["robot", "info", "--urdf", f],
        vec!["scenario", "check", f],
        vec!["run", f, "--out", o],
    ] {
        let r = quick(&args);
        r.refused_with(want);
        assert!(r.stderr.contains(f), "{args:?}: {}", r.stderr);
        assert!(r.secs < 10.0, "{args:?}: {} s", r.secs);
    }
    // A scenario whose [robot] urdf is the FIFO.
    let task1 = quick(&["scenario", "show", "task1"]).stdout;
    let scenario = task1.replacen("builtin:motoman_upj", f, 1);
    assert_ne!(scenario, task1);
    let path = write(dir.path(), "fifo_robot.toml", &scenario);
    let r = quick(&["scenario", "check", &path]);
    r.refused_with(want);
    assert!(r.stderr.contains("key `robot.urdf`"), "{}", r.stderr);
    assert!(!out.exists(), "nothing written");
}

#[test]
fn study_sizes_are_bounded_before_any_work() {
    // Before: accepted and started, memory growing without bound.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("s");
    let o = out.to_str().unwrap();
    for trials in ["1000000000", "18446744073709551615", "100001"] {
        let r = quick(&["study", "--trials", trials, "--seed", "1", "--out", o]);
        r.refused_with(&format!(
            "study parameter `trials` = {trials}: must be at most 100000"
        ));
        assert!(r.secs < 10.0);
    }
    // Trials x methods against the memory budget: 20000 x 4 runs do not fit 64 MiB.
    let r = with_budget(
        "64M",
        &["study", "--trials", "20000", "--seed", "1", "--out", o],
    );
    r.refused_with("80000 (20000 trials x 4 methods): 80000 runs need about 163840000 bytes");
    assert!(!out.exists(), "nothing written");
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}

#[test]
fn a_plot_that_cannot_be_written_is_one_plain_line_naming_it_once() {
    // Before: `drawing plot P: P: backend error: Drawing backend error:
    // ImageError(IoError(Custom { kind: Other, error: "File too large (os error 27)" }))`.
    // Files above 16 KB cannot be written (RLIMIT_FSIZE; SIGXFSZ ignored, so the write fails).
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("s");
    let o = Command::new("bash")
        .arg("-c")
        .arg(format!(
            "trap '' XFSZ; ulimit -f 16; exec '{}' study --trials 1 --seed 1 --methods thesis \
             --shapes rectangle --backend cpu --out '{}'",
            env!("CARGO_BIN_EXE_ibvs"),
            out.display()
        ))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    let line = err.lines().find(|l| l.starts_with("error")).unwrap();
    assert!(line.starts_with("error: drawing plot "), "{line}");
    assert!(
        line.ends_with(".png: File too large (os error 27)"),
        "{line}"
    );
    assert_eq!(
        line.matches(".png").count(),
        1,
        "the file is named once: {line}"
    );
    assert!(
        !line.contains("backend error") && !line.contains("Custom {"),
        "{line}"
    );
    assert!(!out.exists());
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        0,
        "nothing left"
    );
}

#[test]
fn messages_name_the_option_or_file_and_the_value_as_given() {
    // `robot ik` with a target of 1e308 m: "joint `joint_1_s` has the non-finite value NaN",
    // a value nobody gave, before.
    let r = quick(&[
        "robot",
        "ik",
        "--urdf",
        UPJ,
        "--tip",
        "tool0",
        "--position",
        "1e308,0,0.3",
        "--rpy",
        "0,0,0",
    ]);
    r.refused_with("--position 1e308,0,0.3 --rpy 0,0,0: ");
    assert!(!r.stderr.contains("NaN"), "{}", r.stderr);
    // The same from a URDF whose joint origin is 1e308 m.
    let dir = tempfile::tempdir().unwrap();
    let far = std::fs::read_to_string(UPJ).unwrap().replacen(
        r#"xyz="0.150 0 0.300""#,
        r#"xyz="1e308 0 0.300""#,
        1,
    );
    let far = write(dir.path(), "far.urdf", &far);
    let r = quick(&[
        "robot",
        "ik",
        "--urdf",
        &far,
        "--tip",
        "tool0",
        "--position",
        "0.3,0,0.3",
        "--rpy",
        "0,0,0",
    ]);
    r.refused_with("far.urdf (base_link -> tool0): the error between the tip pose and the IK target is not finite");
    assert!(!r.stderr.contains("NaN"), "{}", r.stderr);
    // A scenario path that is a symbolic link loop: "no built-in scenario or file named"
    // before, hiding ELOOP.
    let looped = dir.path().join("loop.toml");
    std::os::unix::fs::symlink(&looped, &looped).unwrap();
    quick(&["scenario", "check", looped.to_str().unwrap()])
        .refused_with("loop.toml: Too many levels of symbolic links");
    // `features --principal 1e308,1e308`: the features overflow, and --principal is named.
    let r = quick(&[
        "features",
        SAMPLE,
        "--backend",
        "cpu",
        "--principal",
        "1e308,1e308",
        "--focal",
        "800",
        "--depth",
        "0.5",
    ]);
    r.refused_with("(with --principal 1e308,1e308)");
    // A teaching failure at `focal = 1e-9` named no file or key; refused by its key now.
    let task1 = quick(&["scenario", "show", "task1"]).stdout;
    let tiny = write(
        dir.path(),
        "tiny.toml",
        &task1.replacen("focal = 1081.0", "focal = 1e-9", 1),
    );
    quick(&["scenario", "check", &tiny])
        .refused_with("tiny.toml: key `camera.focal` = 0.000000001: must be in [1, 1e6] pixels");
}

#[test]
fn long_names_are_shortened_in_messages_and_a_huge_scenario_name_is_refused_at_once() {
    let dir = tempfile::tempdir().unwrap();
    // A 4000-byte path in an error is cut to its start and end.
    let deep = format!("{}{}/x.png", dir.path().display(), "/d".repeat(2000));
    let r = quick(&["features", &deep]);
    r.refused_with("...[");
    assert!(
        r.stderr.len() < 600,
        "{} bytes: {}",
        r.stderr.len(),
        r.stderr
    );
    assert!(r.stderr.contains("/x.png: no such file"), "{}", r.stderr);
    // A 900 KB scenario name: `run` took 36 s and printed a 900 KB line before.
    let task1 = quick(&["scenario", "show", "task1"]).stdout;
    let named = task1.replacen(
        "name = \"task1\"",
        &format!("name = \"{}\"", "n".repeat(900_000)),
        1,
    );
    let path = write(dir.path(), "named.toml", &named);
    let out = dir.path().join("o");
    let r = quick(&["run", &path, "--out", out.to_str().unwrap()]);
    r.refused_with("key `name`");
    assert!(
        r.stderr
            .contains("(900000 bytes): must be at most 200 bytes"),
        "{}",
        r.stderr
    );
    assert!(
        r.secs < 10.0 && r.stderr.len() < 600,
        "{} s, {} bytes",
        r.secs,
        r.stderr.len()
    );
    assert!(!out.exists());
}
