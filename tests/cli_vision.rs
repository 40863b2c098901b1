//! The `ibvs preprocess` and `ibvs features` commands, run as the built binary: outputs equal the
//! library's exact stages (docs/reference.md sections 2 and 3), and bad input gives one error line
//! naming the file, a non-zero exit and no output.

use ibvs::features::ThesisFeatures;
use ibvs::vision::{self, Params, RawMoments};
use image::{GrayImage, Luma};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const SAMPLE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/sample_frame.png");

fn ibvs(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ibvs"))
        .args(args)
        .output()
        .expect("the ibvs binary runs")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn ok_json(o: &Output) -> Value {
    assert!(o.status.success(), "ibvs failed: {}", stderr(o));
    serde_json::from_str(&stdout(o)).expect("stdout is one JSON object")
}

fn s(p: &Path) -> &str {
    p.to_str().expect("temporary paths are UTF-8")
}

/// A small frame with the traits of a real one: uneven light, a dark object touching the left
/// border, pixel noise and isolated dark speckles.
fn test_frame(w: u32, h: u32) -> GrayImage {
    GrayImage::from_fn(w, h, |u, v| {
        let noise = (u * 7 + v * 13) % 5;
        let bg = 120 + 80 * u / w + 20 * v / h + noise;
        let object = u < w / 3 && v > h / 4 && v < 3 * h / 4;
        let speckle = u > w / 2 && (u * 31 + v * 17) % 97 == 0;
        Luma([if object {
            30 + noise as u8
        } else if speckle {
            10
        } else {
            bg as u8
        }])
    })
}

/// Moments of a JSON object `{"m00": int, ...}` as exact integers.
fn json_moment(v: &Value, key: &str) -> u128 {
    let n = v.get(key).unwrap_or_else(|| panic!("missing {key}"));
    assert!(n.is_number(), "{key} is a JSON number");
    n.to_string()
        .parse()
        .unwrap_or_else(|_| panic!("{key} = {n} is an integer"))
}

#[test]
fn preprocess_writes_the_four_stages_of_the_reference() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("frame.png");
    let frame = test_frame(97, 61);
    frame.save(&input).unwrap();
    let out = dir.path().join("stages");
    let o = ibvs(&[
        "preprocess",
        s(&input),
        "--out",
        s(&out),
        "--radius",
        "4",
        "--speckle-radius",
        "1",
        "--backend",
        "reference",
    ]);
    let report = ok_json(&o);
    let params = Params {
        radius: 4,
        speckle_radius: 1,
        ..Default::default()
    };
    let want = vision::preprocess(&frame, &params).unwrap();
    for (name, img) in [
        ("closed.png", &want.closed),
        ("enhanced.png", &want.enhanced),
        ("binary.png", &want.binary),
        ("mask.png", &want.mask),
    ] {
        let got = image::open(out.join(name)).unwrap();
        assert_eq!(got.color(), image::ColorType::L8, "{name} is 8-bit gray");
        assert!(got.to_luma8() == *img, "{name} differs from the library");
    }
    let objects = want.mask.iter().filter(|&&p| p == 255).count();
    assert!(objects > 0 && objects < 97 * 61);
    assert_eq!(report["threshold"], want.threshold);
    assert_eq!(report["object_pixels"], objects);
    assert_eq!(report["sum"], want.gain.sum);
    let mean = want.gain.sum as f64 / (97.0 * 61.0);
    assert!((report["mean"].as_f64().unwrap() - mean).abs() < 1e-12);
    assert!((report["gain"].as_f64().unwrap() - 255.0 / mean).abs() < 1e-12);
    // Nothing but the output folder and the input is left beside it.
    let mut names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    assert_eq!(names, ["frame.png", "stages"]);
}

#[test]
fn preprocess_into_a_folder_with_files_is_refused_and_changes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("frame.pgm");
    test_frame(120, 90).save(&input).unwrap();
    let out = dir.path().join("out");
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("mask.png"), b"old").unwrap();
    std::fs::write(out.join("notes.txt"), b"kept").unwrap();
    let o = ibvs(&[
        "preprocess",
        s(&input),
        "--out",
        s(&out),
        "--backend",
        "cpu",
    ]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("is a folder that is not empty"),
        "{}",
        stderr(&o)
    );
    assert_eq!(std::fs::read(out.join("mask.png")).unwrap(), b"old");
    assert_eq!(std::fs::read(out.join("notes.txt")).unwrap(), b"kept");
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2);
}

#[test]
fn features_json_has_exact_moments_central_moments_and_thesis_features() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("frame.bmp");
    let frame = test_frame(83, 57);
    image::DynamicImage::ImageLuma8(frame.clone())
        .to_rgb8()
        .save(&input)
        .unwrap();
    let o = ibvs(&["features", s(&input), "--json", "--radius", "3"]);
    let v = ok_json(&o);
    let params = Params {
        radius: 3,
        ..Default::default()
    };
    let stages = vision::preprocess(&frame, &params).unwrap();
    let m = RawMoments::of_mask(&stages.mask);
    assert_eq!(v["width"], 83);
    assert_eq!(v["height"], 57);
    assert_eq!(v["threshold"], stages.threshold);
    let moments = v["moments"].as_object().unwrap();
    assert_eq!(moments.len(), 28, "every m_pq with p + q <= 6");
    for p in 0..=6 {
        for q in 0..=6 - p {
            assert_eq!(json_moment(&v["moments"], &format!("m{p}{q}")), m.get(p, q));
        }
    }
    let central = v["central"].as_object().unwrap();
    assert_eq!(central.len(), 25, "every mu_pq with 2 <= p + q <= 6");
    let mu = m.central().unwrap();
    for (key, value) in central {
        let p = usize::from(key.as_bytes()[2] - b'0');
        let q = usize::from(key.as_bytes()[3] - b'0');
        assert_eq!(value.as_f64().unwrap(), mu.get(p, q), "{key}");
    }
    let f = ThesisFeatures::from_raw(&m, 41.0, 28.0).unwrap();
    let t = &v["features"]["thesis"];
    for (key, want) in [
        ("xg", f.xg),
        ("yg", f.yg),
        ("area", f.area),
        ("alpha", f.alpha),
        ("sx", f.sx),
        ("sy", f.sy),
    ] {
        assert_eq!(t[key].as_f64().unwrap(), want, "features.thesis.{key}");
    }
}

#[test]
fn features_of_a_mask_with_a_principal_point() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("mask.png");
    // Any nonzero pixel is object: a 5x3 rectangle at u in 2..=6, v in 1..=3, value 1.
    let mask = GrayImage::from_fn(10, 6, |u, v| {
        Luma([u8::from((2..=6).contains(&u) && (1..=3).contains(&v))])
    });
    mask.save(&input).unwrap();
    let o = ibvs(&[
        "features",
        s(&input),
        "--binary",
        "--principal",
        "-1.5,-2",
        "--json",
    ]);
    let v = ok_json(&o);
    assert!(v["threshold"].is_null());
    assert_eq!(json_moment(&v["moments"], "m00"), 15);
    assert_eq!(json_moment(&v["moments"], "m10"), 3 * (2 + 3 + 4 + 5 + 6));
    assert_eq!(json_moment(&v["moments"], "m02"), 5 * (1 + 4 + 9));
    // mu20 = 3 * sum (u - 4)^2 = 30, mu02 = 5 * 2 = 10, a rectangle has mu11 = mu30 = 0.
    assert!((v["central"]["mu20"].as_f64().unwrap() - 30.0).abs() < 1e-12);
    assert!((v["central"]["mu02"].as_f64().unwrap() - 10.0).abs() < 1e-12);
    let t = &v["features"]["thesis"];
    assert_eq!(t["xg"].as_f64().unwrap(), 4.0 + 1.5);
    assert_eq!(t["yg"].as_f64().unwrap(), 2.0 + 2.0);
    assert_eq!(t["area"].as_f64().unwrap(), 15.0);
    assert_eq!(t["alpha"].as_f64().unwrap(), 0.0);
    assert!((t["sx"].as_f64().unwrap() - 0.1).abs() < 1e-12);
    assert!(t["sy"].as_f64().unwrap().abs() < 1e-12);
}

#[test]
fn features_on_the_sample_frame_finds_the_tilted_rectangle() {
    let v = ok_json(&ibvs(&["features", SAMPLE, "--json"]));
    let t = &v["features"]["thesis"];
    // The rectangle is 241 x 141 pixels turned by 30 degrees, centred at (330, 250).
    let area = t["area"].as_f64().unwrap();
    assert!((area - 241.0 * 141.0).abs() < 0.02 * area, "area {area}");
    assert!((t["xg"].as_f64().unwrap() - (330.0 - 319.5)).abs() < 1.0);
    assert!((t["yg"].as_f64().unwrap() - (250.0 - 239.5)).abs() < 1.0);
    let alpha = t["alpha"].as_f64().unwrap().to_degrees();
    assert!((alpha - 30.0).abs() < 1.0, "alpha {alpha} deg");
    // Without --json: a short summary, the notice of the automatic backend on stderr only once.
    let o = ibvs(&["features", SAMPLE]);
    assert!(o.status.success());
    assert!(stdout(&o).contains("thesis: "), "{}", stdout(&o));
    // Besides it, one line says why no interaction matrix is printed (no --focal, no depth).
    let err = stderr(&o);
    assert!(
        err.lines().filter(|l| l.contains("backend")).count() <= 1,
        "{err}"
    );
    assert!(err.lines().count() <= 2, "{err}");
}

/// Runs `ibvs ARGS` and checks the failure: one line on stderr naming `file` and containing
/// `reason`, nothing on stdout, exit status 1.
fn fails(args: &[&str], file: &Path, reason: &str) {
    let o = ibvs(args);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{args:?}: {err}");
    assert!(o.stdout.is_empty(), "{args:?} printed {}", stdout(&o));
    assert_eq!(err.trim_end().lines().count(), 1, "one error line: {err}");
    assert!(err.starts_with("error: "), "{err}");
    assert!(err.contains(s(file)), "{err} names {}", file.display());
    assert!(err.contains(reason), "{err} says {reason}");
    assert!(!err.contains("panicked"), "{err}");
}

/// The bad inputs: for `preprocess` (no output folder, nothing left beside it) and `features`.
fn bad_input(file: &Path, reason: &str, features_too: bool) {
    let scratch = tempfile::tempdir().unwrap();
    let out = scratch.path().join("out");
    fails(&["preprocess", s(file), "--out", s(&out)], file, reason);
    assert_eq!(
        std::fs::read_dir(scratch.path()).unwrap().count(),
        0,
        "no output left"
    );
    if features_too {
        fails(&["features", s(file), "--json"], file, reason);
    }
}

#[test]
fn bad_files_give_one_error_line_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let p = |name: &str| -> PathBuf { dir.path().join(name) };

    bad_input(&p("missing.png"), "no such file", true);
    std::fs::create_dir(p("folder.png")).unwrap();
    bad_input(&p("folder.png"), "cannot read the file", true);
    std::fs::write(p("notes.png"), b"this is not an image\n").unwrap();
    bad_input(&p("notes.png"), "unsupported image format", true);

    let mut png = Vec::new();
    test_frame(64, 48)
        .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .unwrap();
    std::fs::write(p("cut.png"), &png[..png.len() / 2]).unwrap();
    bad_input(&p("cut.png"), "truncated or corrupt image", true);
    std::fs::write(p("cut.pgm"), b"P5\n20 10\n255\nabc").unwrap();
    bad_input(&p("cut.pgm"), "truncated or corrupt image", true);
    std::fs::write(p("empty.pgm"), b"P5\n0 0\n255\n").unwrap();
    bad_input(&p("empty.pgm"), "image", true);

    GrayImage::new(16, 9).save(p("black.png")).unwrap();
    bad_input(&p("black.png"), "all black (mean 0)", true);
    GrayImage::from_pixel(16, 9, Luma([100]))
        .save(p("gray.png"))
        .unwrap();
    bad_input(&p("gray.png"), "single gray level", true);
}

#[test]
fn an_empty_mask_has_no_features() {
    let dir = tempfile::tempdir().unwrap();
    // One dark pixel: without the closing Otsu makes it the object; the opening removes it.
    let mut frame = GrayImage::from_pixel(30, 20, Luma([180]));
    frame.put_pixel(12, 7, Luma([20]));
    let input = dir.path().join("speck.png");
    frame.save(&input).unwrap();
    fails(
        &["features", s(&input), "--json", "--radius", "0"],
        &input,
        "no object",
    );
    // The stage images of such a frame are still a valid result.
    let out = dir.path().join("out");
    let report = ok_json(&ibvs(&[
        "preprocess",
        s(&input),
        "--out",
        s(&out),
        "--radius",
        "0",
    ]));
    assert_eq!(report["object_pixels"], 0);
    assert_eq!(report["binary_pixels"], 1);

    let mask = dir.path().join("zeros.png");
    GrayImage::new(8, 8).save(&mask).unwrap();
    fails(&["features", s(&mask), "--binary"], &mask, "no object");
}

#[test]
fn a_huge_radius_is_handled_at_once() {
    // A disk larger than the frame closes it to its maximum M, so I + C >= M >= mean everywhere
    // and eq. 2.7 saturates every pixel: one gray level, no threshold (and no hang or overflow).
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("frame.png");
    test_frame(20, 10).save(&input).unwrap();
    let out = dir.path().join("out");
    let args = |radius| {
        [
            "preprocess",
            s(&input),
            "--out",
            s(&out),
            "--radius",
            radius,
        ]
    };
    fails(&args("1024"), &input, "single gray level (255)");
    assert!(!out.exists());
    // Beyond the stated limit the radius itself is the error, not its effect on the image.
    let o = ibvs(&args("4000000000"));
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert_eq!(
        err.trim_end(),
        "error: the closing radius r 4000000000 is above the limit of 1024 pixels"
    );
    assert!(!out.exists());
}
