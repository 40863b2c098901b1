//! `ibvs features --focal F (--depth Z | --plane A,B,C)`: the interaction matrices it prints
//! are the library's, and bad input is one clear error.

use ibvs::features::{NormalizedMoments, Plane, TahriFeatures, TahriReference, ThesisFeatures};
use ibvs::vision::RawMoments;
use std::process::Command;

fn ellipse_mask(dir: &std::path::Path) -> (std::path::PathBuf, image::GrayImage) {
    // A tilted, off-centre ellipse with a bump so that it is not centrally symmetric.
    let img = image::GrayImage::from_fn(160, 120, |u, v| {
        let (x, y) = (u as f64 - 70.0, v as f64 - 55.0);
        let (c, s) = (0.5f64.cos(), 0.5f64.sin());
        let (p, q) = (c * x + s * y, -s * x + c * y);
        let inside = (p / 40.0).powi(2) + (q / 18.0).powi(2) <= 1.0
            || ((x - 30.0).powi(2) + (y - 20.0).powi(2)) <= 100.0;
        image::Luma([if inside { 255 } else { 0 }])
    });
    let path = dir.join("mask.png");
    img.save(&path).unwrap();
    (path, img)
}

fn ibvs(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_ibvs"))
        .args(args)
        .output()
        .unwrap()
}

fn matrix(v: &serde_json::Value) -> Vec<Vec<f64>> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|r| {
            r.as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect()
        })
        .collect()
}

#[test]
fn features_prints_the_library_interaction_matrices() {
    let dir = tempfile::tempdir().unwrap();
    let (path, img) = ellipse_mask(dir.path());
    let p = path.to_str().unwrap();
    let out = ibvs(&[
        "features",
        p,
        "--binary",
        "--json",
        "--focal",
        "900",
        "--plane",
        "-0.1,0.2,1.4",
        "--ref-depth",
        "0.7",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let m = RawMoments::of_mask(&img);
    let (u0, v0) = (79.5, 59.5);
    let plane = Plane::new(-0.1, 0.2, 1.4).unwrap();
    let want = ThesisFeatures::interaction_from_raw(&m, u0, v0, 900.0, &plane).unwrap();
    let got = matrix(&j["interaction"]["thesis"]);
    assert_eq!(got.len(), 6);
    let n = NormalizedMoments::from_pixels(&m.central().unwrap(), u0, v0, 900.0).unwrap();
    let r = TahriReference::new(n.m00, 0.7).unwrap();
    let want_t = TahriFeatures::interaction(&n, &r, &plane).unwrap();
    let got_t = matrix(&j["interaction"]["tahri"]);
    for i in 0..6 {
        assert_eq!(got[i].len(), 6);
        for k in 0..6 {
            assert_eq!(got[i][k], want[(i, k)], "thesis ({i}, {k})");
            assert_eq!(got_t[i][k], want_t[(i, k)], "tahri ({i}, {k})");
        }
    }
    let f = TahriFeatures::from_moments(&n, &r).unwrap();
    assert_eq!(j["features"]["tahri"]["an"].as_f64().unwrap(), f.an);
    assert!(
        (f.an - 0.7).abs() < 1e-12,
        "default reference area is the current one"
    );
    // A fronto-parallel depth is the plane (0, 0, 1/Z); --set thesis prints only that matrix.
    let out = ibvs(&[
        "features", p, "--binary", "--json", "--focal", "900", "--depth", "2", "--set", "thesis",
    ]);
    assert!(out.status.success());
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let want = ThesisFeatures::interaction_from_raw(
        &m,
        u0,
        v0,
        900.0,
        &Plane::fronto_parallel(2.0).unwrap(),
    )
    .unwrap();
    assert_eq!(matrix(&j["interaction"]["thesis"])[2][2], want[(2, 2)]);
    assert!(j["interaction"].get("tahri").is_none());
    assert!(j["features"].get("tahri").is_none());
}

#[test]
fn without_focal_and_depth_no_interaction_and_one_stderr_line() {
    let dir = tempfile::tempdir().unwrap();
    let (path, _) = ellipse_mask(dir.path());
    let out = ibvs(&["features", path.to_str().unwrap(), "--binary", "--json"]);
    assert!(out.status.success());
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(j.get("interaction").is_none());
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("--focal"), "{err}");
}

#[test]
fn bad_camera_arguments_are_one_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let (path, _) = ellipse_mask(dir.path());
    let p = path.to_str().unwrap();
    for (args, needle) in [
        (vec!["--focal", "900", "--depth", "-1"], "--depth -1"),
        (vec!["--focal", "0", "--depth", "1"], "--focal 0"),
        (vec!["--focal", "900", "--plane", "1,2"], "A,B,C"),
        (
            vec!["--focal", "900", "--plane", "0,0,-1"],
            "behind the camera",
        ),
        (
            vec!["--focal", "900", "--depth", "1", "--ref-depth", "0"],
            "depth",
        ),
    ] {
        let mut all = vec!["features", p, "--binary", "--json"];
        all.extend(args.iter());
        let out = ibvs(&all);
        assert!(!out.status.success(), "{args:?}");
        assert!(out.stdout.is_empty(), "{args:?}: no half-written output");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(needle), "{args:?}: {err}");
    }
}
