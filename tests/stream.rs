//! `ibvs stream`: JSON lines per frame, the truncated-frame error, the closed pipe (an error) and lost objects.

use ibvs::vision::{FeatureExtractor, Params, ReferenceExtractor};
use image::{GrayImage, Luma};
use std::io::{BufRead, BufReader, Write};
use std::process::{Command, Output, Stdio};

const W: u32 = 64;
const H: u32 = 48;

fn ibvs() -> Command {
    Command::new(env!("CARGO_BIN_EXE_ibvs"))
}

/// A dark 37x25 ellipse at `(cu, cv)` (wider than the closing's disk, and with a defined
/// orientation) on an uneven bright background.
fn object(cu: i32, cv: i32) -> GrayImage {
    GrayImage::from_fn(W, H, |u, v| {
        let inside = 4 * (u as i32 - cu).pow(2) + 9 * (v as i32 - cv).pow(2) <= 1296;
        Luma([if inside {
            40
        } else {
            170 + ((u * 3 + v) % 20) as u8
        }])
    })
}

/// A bright frame with isolated dark pixels only: with `--radius 0` Otsu finds them and the
/// opening removes them all.
fn speckles() -> GrayImage {
    GrayImage::from_fn(W, H, |u, v| {
        Luma([if u % 9 == 4 && v % 7 == 3 { 10 } else { 200 }])
    })
}

fn stream(args: &[&str], input: &[u8]) -> Output {
    let mut child = ibvs()
        .arg("stream")
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("ibvs starts");
    let mut stdin = child.stdin.take().expect("stdin");
    let data = input.to_vec();
    let writer = std::thread::spawn(move || {
        let _ = stdin.write_all(&data);
    });
    let out = child.wait_with_output().expect("ibvs runs");
    writer.join().expect("writer");
    out
}

/// `ibvs stream` with stdin a regular file holding `skip` other bytes and then `input`, and
/// positioned after those bytes.
fn stream_from_file(args: &[&str], input: &[u8], skip: usize) -> Output {
    use std::io::{Seek, SeekFrom};
    let mut file = tempfile::tempfile().expect("a temporary file");
    file.write_all(&vec![0x5a; skip]).expect("written");
    file.write_all(input).expect("written");
    file.seek(SeekFrom::Start(skip as u64)).expect("seek");
    ibvs()
        .arg("stream")
        .args(args)
        .stdin(Stdio::from(file))
        .output()
        .expect("ibvs runs")
}

fn size_args() -> Vec<String> {
    vec![
        "--width".into(),
        W.to_string(),
        "--height".into(),
        H.to_string(),
    ]
}

fn lines(out: &Output) -> Vec<serde_json::Value> {
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).expect("each line is JSON"))
        .collect()
}

fn pgm(img: &GrayImage) -> Vec<u8> {
    let mut v = format!("P5\n# frame\n{} {}\n255\n", img.width(), img.height()).into_bytes();
    v.extend_from_slice(img.as_raw());
    v
}

#[test]
fn each_frame_gives_one_json_line_with_the_reference_moments() {
    let frames = [object(20, 20), object(40, 25), object(30, 30)];
    let raw: Vec<u8> = frames.iter().flat_map(|f| f.as_raw().clone()).collect();
    let args = size_args();
    let mut a: Vec<&str> = args.iter().map(String::as_str).collect();
    a.extend(["--backend", "cpu"]);
    let out = stream(&a, &raw);
    assert!(
        out.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let got = lines(&out);
    assert_eq!(got.len(), 3);
    let mut reference = ReferenceExtractor {
        params: Params::default(),
    };
    for (i, (line, img)) in got.iter().zip(&frames).enumerate() {
        let r = reference.extract(img).unwrap();
        assert_eq!(line["index"], i as u64);
        assert_eq!(line["lost"], false);
        assert_eq!(line["threshold"], u64::from(r.threshold));
        assert_eq!(line["moments"]["m00"], r.moments.area());
        assert_eq!(line["moments"]["m10"], r.moments.get(1, 0) as u64);
        assert_eq!(line["moments"]["m01"], r.moments.get(0, 1) as u64);
        let xg = r.moments.get(1, 0) as f64 / r.moments.get(0, 0) as f64 - f64::from(W - 1) / 2.0;
        assert!((line["features"]["xg"].as_f64().unwrap() - xg).abs() < 1e-9);
    }
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("3 frames") && err.contains("frames/s"),
        "stderr: {err}"
    );

    // The same frames as concatenated PGM give the same lines.
    let pgms: Vec<u8> = frames.iter().flat_map(pgm).collect();
    a.extend(["--format", "pgm"]);
    let out_pgm = stream(&a, &pgms);
    assert!(
        out_pgm.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&out_pgm.stderr)
    );
    assert_eq!(lines(&out_pgm), got);
}

#[test]
fn a_truncated_last_frame_is_an_error_that_says_how_many_bytes_arrived() {
    let mut raw = object(20, 20).into_raw();
    raw.extend_from_slice(&object(30, 30).as_raw()[..1000]);
    let args = size_args();
    let a: Vec<&str> = args.iter().map(String::as_str).collect();
    let out = stream(&a, &raw);
    assert!(!out.status.success());
    assert_eq!(lines(&out).len(), 1, "the whole first frame is reported");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("truncated frame 1") && err.contains(&format!("1000 of {} bytes", W * H)),
        "stderr: {err}"
    );
}

#[test]
fn a_lost_object_gives_a_line_saying_so_and_the_stream_goes_on() {
    let flat = GrayImage::from_pixel(W, H, Luma([90]));
    let frames = [object(20, 20), speckles(), flat, object(40, 30)];
    let raw: Vec<u8> = frames.iter().flat_map(|f| f.as_raw().clone()).collect();
    let args = size_args();
    let mut a: Vec<&str> = args.iter().map(String::as_str).collect();
    a.extend(["--backend", "cpu", "--radius", "0"]);
    let out = stream(&a, &raw);
    assert!(
        out.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let got = lines(&out);
    assert_eq!(got.len(), 4);
    assert_eq!(got[0]["lost"], false);
    assert_eq!(got[1]["lost"], true);
    assert!(
        got[1]["reason"].as_str().unwrap().contains("no object"),
        "{}",
        got[1]
    );
    assert_eq!(got[2]["lost"], true);
    assert!(
        got[2]["reason"]
            .as_str()
            .unwrap()
            .contains("single gray level"),
        "{}",
        got[2]
    );
    assert_eq!(got[3]["lost"], false);
    assert_eq!(got[3]["index"], 3);
}

#[test]
fn a_closed_stdout_ends_the_stream_with_an_error() {
    let mut child = ibvs()
        .arg("stream")
        .args(size_args())
        .args(["--backend", "cpu"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("ibvs starts");
    let mut stdin = child.stdin.take().expect("stdin");
    let frame = object(25, 25).into_raw();
    // Endless frames until ibvs goes away.
    let writer = std::thread::spawn(move || while stdin.write_all(&frame).is_ok() {});
    let mut stdout = BufReader::new(child.stdout.take().expect("stdout"));
    let mut first = String::new();
    stdout.read_line(&mut first).expect("one line");
    assert!(first.contains("\"index\":0"), "{first}");
    drop(stdout);
    let out = child.wait_with_output().expect("ibvs ends");
    writer.join().expect("writer");
    // The lines after the first were lost: that is a failure, said in one line.
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "exit {:?}", out.status);
    assert!(
        err.contains("stdout was closed by its reader"),
        "stderr: {err}"
    );
    assert_eq!(err.lines().count(), 1, "stderr: {err}");
}

#[test]
fn bad_sizes_and_headers_are_clear_errors() {
    let out = stream(&["--width", "0", "--height", "5"], b"");
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--width and --height must be positive"));

    let args = size_args();
    let mut a: Vec<&str> = args.iter().map(String::as_str).collect();
    a.extend(["--format", "pgm"]);
    let wrong = GrayImage::from_pixel(W + 1, H, Luma([100]));
    let out = stream(&a, &pgm(&wrong));
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains(&format!("frame 0 on stdin is {}x{H}", W + 1)),
        "stderr: {err}"
    );

    let out = stream(&a, b"P2\n64 48\n255\n");
    assert!(String::from_utf8_lossy(&out.stderr).contains("not a binary PGM"));
    assert!(!out.status.success());

    // An empty input is zero frames, not an error.
    let out = stream(&a, b"");
    assert!(out.status.success());
    assert!(out.stdout.is_empty());
}

/// Frames of every kind: objects at many places, lost objects, all-black frames (an error line).
fn mixed_frames(n: usize) -> Vec<GrayImage> {
    (0..n)
        .map(|i| match i % 7 {
            3 => speckles(),
            5 => GrayImage::new(W, H),
            _ => object(18 + (i * 5 % 28) as i32, 18 + (i * 3 % 12) as i32),
        })
        .collect()
}

#[test]
fn several_threads_give_the_one_thread_output_byte_for_byte_in_frame_order() {
    let frames = mixed_frames(40);
    let raw: Vec<u8> = frames.iter().flat_map(|f| f.as_raw().clone()).collect();
    let args = size_args();
    let run = |threads: &str| {
        let mut a: Vec<&str> = args.iter().map(String::as_str).collect();
        a.extend(["--backend", "cpu", "--threads", threads]);
        let out = stream(&a, &raw);
        assert!(
            out.status.success(),
            "--threads {threads}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        out
    };
    let one = run("1");
    assert_eq!(lines(&one).len(), 40);
    for (i, line) in lines(&one).iter().enumerate() {
        assert_eq!(line["index"], i as u64);
    }
    for threads in ["2", "3", "8"] {
        let many = run(threads);
        assert_eq!(
            String::from_utf8_lossy(&many.stdout),
            String::from_utf8_lossy(&one.stdout),
            "--threads {threads}"
        );
        let err = String::from_utf8_lossy(&many.stderr);
        assert!(
            err.contains(&format!("{threads} threads, stdin read in turn")),
            "stderr: {err}"
        );
    }
    // From a regular file the workers read frames by position, all at once: the same lines,
    // also when the file's frames start where stdin was left (after 13 other bytes).
    for (threads, skip) in [("1", 0), ("2", 0), ("3", 13), ("8", 13)] {
        let mut a: Vec<&str> = args.iter().map(String::as_str).collect();
        a.extend(["--backend", "cpu", "--threads", threads]);
        let out = stream_from_file(&a, &raw, skip);
        assert!(
            out.status.success(),
            "--threads {threads}, from a file: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert_eq!(
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&one.stdout),
            "--threads {threads}, from a file at {skip}"
        );
        let err = String::from_utf8_lossy(&out.stderr);
        if threads != "1" {
            assert!(
                err.contains(&format!("{threads} threads, stdin read by position")),
                "stderr: {err}"
            );
        }
    }
}

#[test]
fn several_threads_report_every_frame_before_a_truncated_one() {
    let frames = mixed_frames(9);
    let mut raw: Vec<u8> = frames.iter().flat_map(|f| f.as_raw().clone()).collect();
    raw.extend_from_slice(&object(30, 30).as_raw()[..77]);
    let args = size_args();
    let mut a: Vec<&str> = args.iter().map(String::as_str).collect();
    a.extend(["--backend", "cpu", "--threads", "4"]);
    for (out, input) in [
        (stream(&a, &raw), "pipe"),
        (stream_from_file(&a, &raw, 0), "file"),
    ] {
        assert!(!out.status.success(), "{input}");
        let got = lines(&out);
        assert_eq!(got.len(), 9, "every whole frame is reported ({input})");
        for (i, line) in got.iter().enumerate() {
            assert_eq!(line["index"], i as u64, "{input}");
        }
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains(&format!(
                "truncated frame 9 on stdin: 77 of {} bytes arrived",
                W * H
            )),
            "stderr ({input}): {err}"
        );
    }
}

#[test]
fn several_threads_read_pgm_frames_in_order_up_to_a_bad_header() {
    let frames = mixed_frames(20);
    let mut data: Vec<u8> = frames.iter().flat_map(pgm).collect();
    let args = size_args();
    let run = |threads: &str, data: &[u8]| {
        let mut a: Vec<&str> = args.iter().map(String::as_str).collect();
        a.extend(["--backend", "cpu", "--format", "pgm", "--threads", threads]);
        stream(&a, data)
    };
    let one = run("1", &data);
    assert!(
        one.status.success(),
        "{}",
        String::from_utf8_lossy(&one.stderr)
    );
    assert_eq!(lines(&one).len(), 20);
    // Frame 20 has a bad magic: the 20 before it are written, then the error.
    data.extend_from_slice(b"P6\n64 48\n255\n");
    for threads in ["2", "3", "8"] {
        let many = run(threads, &data);
        assert!(!many.status.success(), "--threads {threads}");
        assert_eq!(
            String::from_utf8_lossy(&many.stdout),
            String::from_utf8_lossy(&one.stdout),
            "--threads {threads}"
        );
        let err = String::from_utf8_lossy(&many.stderr);
        assert!(err.contains("frame 20 on stdin"), "stderr: {err}");
    }
}

#[test]
fn zero_threads_is_a_clear_error() {
    let args = size_args();
    let mut a: Vec<&str> = args.iter().map(String::as_str).collect();
    a.extend(["--threads", "0"]);
    let out = stream(&a, &[]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--threads"), "stderr: {err}");
}
