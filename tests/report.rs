//! A run's pictures and report as a reader gets them: every chart has its title, axis titles
//! with units and legend entries (read from the SVG's text), the report links only files that
//! exist, the animation holds the run, and task 1's outputs stay small.

use ibvs::backend::{self, BackendKind};
use ibvs::report::output::write_run_with;
use ibvs::report::{ReportOptions, broken_links, svg_texts};
use ibvs::sim::{RunOptions, RunResult, Scenario, simulate};
use std::path::Path;

fn run(name: &str, edit: impl Fn(&mut Scenario)) -> RunResult {
    let mut sc = Scenario::load(name).unwrap();
    edit(&mut sc);
    let mut ex = backend::open(BackendKind::Cpu, sc.vision)
        .unwrap()
        .extractor;
    simulate(&sc, ex.as_mut(), &RunOptions::default(), &mut |_, _, _| {}).unwrap()
}

fn texts(dir: &Path, stem: &str) -> Vec<String> {
    let svg = std::fs::read_to_string(dir.join("plots").join(format!("{stem}.svg")))
        .unwrap_or_else(|e| panic!("{stem}.svg: {e}"));
    svg_texts(&svg)
}

fn has(texts: &[String], want: &str, what: &str) {
    assert!(
        texts.iter().any(|t| t == want),
        "{what}: `{want}` missing among {texts:?}"
    );
}

fn tree_size(dir: &Path) -> u64 {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            if e.file_type().unwrap().is_dir() {
                tree_size(&e.path())
            } else {
                e.metadata().unwrap().len()
            }
        })
        .sum()
}

#[test]
fn task1_report_plots_frames_and_animation() {
    let r = run("task1", |_| {});
    let root = tempfile::tempdir().unwrap();
    let out = root.path().join("task1");
    write_run_with(&r, &out, false, &ReportOptions::default()).unwrap();

    // Every chart: title naming the scenario, axis titles with units, legend, tick values.
    let time = ["time (s)", "stage 2", "stage 3", "stage 4"];
    let expect: [(&str, Vec<&str>); 5] = [
        (
            "errors",
            vec![
                "error (px)",
                "error (px²)",
                "error (deg)",
                "error (unitless)",
                "xg − xg*",
                "yg − yg*",
                "a − a*",
                "α − α*",
                "sx − sx*",
                "sy − sy*",
            ],
        ),
        (
            "velocity",
            vec![
                "linear velocity (m/s)",
                "angular velocity (rad/s)",
                "vx",
                "vy",
                "vz",
                "wx",
                "wy",
                "wz",
            ],
        ),
        (
            "pose_depth",
            vec![
                "position error (mm)",
                "rotation error (deg)",
                "depth (m)",
                "estimate (eq. 3.54)",
                "true depth of the target centre",
            ],
        ),
        (
            "centroid",
            vec![
                "u (px)",
                "v (px, downwards)",
                "stage 2",
                "stage 3",
                "stage 4",
                "start",
                "taught centroid",
            ],
        ),
        (
            "camera_path",
            vec![
                "world x (m)",
                "world y (m)",
                "world z (m)",
                "target",
                "start",
                "taught camera position",
            ],
        ),
    ];
    for (stem, wants) in &expect {
        let t = texts(&out, stem);
        assert!(
            t.iter().any(|x| x.starts_with("task1 (thesis law): ")),
            "{stem}: no title naming the scenario: {t:?}"
        );
        for w in wants {
            has(&t, w, stem);
        }
        if ["errors", "velocity", "pose_depth"].contains(stem) {
            for w in time {
                has(&t, w, stem);
            }
        }
        let numbers = t.iter().filter(|x| x.parse::<f64>().is_ok()).count();
        assert!(numbers >= 8, "{stem}: only {numbers} tick values: {t:?}");
        assert!(out.join("plots").join(format!("{stem}.png")).is_file());
    }

    // Annotated frames beside every raw frame.
    for (name, _) in &r.frames {
        assert!(
            out.join(format!("frames/annotated/{name}.png")).is_file(),
            "{name}"
        );
    }

    // The animation: the taught view, the servo, the final frame.
    let gif = out.join("animation.gif");
    let size = std::fs::metadata(&gif).unwrap().len();
    use image::AnimationDecoder;
    let frames = image::codecs::gif::GifDecoder::new(std::io::BufReader::new(
        std::fs::File::open(&gif).unwrap(),
    ))
    .unwrap()
    .into_frames()
    .collect_frames()
    .unwrap();
    assert!(frames.len() >= 20, "{} animation frames", frames.len());
    assert_eq!(frames[0].buffer().dimensions(), (320, 240));
    assert!(size < 1_000_000, "animation {size} bytes");

    // The page: every link is a file beside it; the thesis' Table 5-1 numbers are shown.
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert_eq!(broken_links(&html, &out), Vec::<String>::new());
    for want in [
        "animation.gif",
        "plots/errors.png",
        "frames/annotated/final.png",
        "Table 5-1",
        "-278.4",
        "22800",
    ] {
        assert!(html.contains(want), "report.html lacks {want}");
    }
    let total = tree_size(&out);
    assert!(total < 5_000_000, "task1 outputs {total} bytes");

    // Without the animation: no GIF and no link to one.
    let quiet = root.path().join("quiet");
    write_run_with(&r, &quiet, false, &ReportOptions { animation: false }).unwrap();
    assert!(!quiet.join("animation.gif").exists());
    let html = std::fs::read_to_string(quiet.join("report.html")).unwrap();
    assert!(!html.contains("animation.gif"));
    assert!(broken_links(&html, &quiet).is_empty());
}

#[test]
fn point_law_frames_show_detected_and_taught_corners() {
    // The occlusion scenario's start sees the whole rectangle (task 1's does not: the point law
    // stops there at once, its corners hidden by the image border); without its card.
    let r = run("occlusion", |sc| {
        sc.occluder = None;
        sc.control.method = ibvs::control::Method::Points;
        sc.sim.max_iterations = 12;
    });
    assert_eq!(
        r.pictures.taught_corners.len(),
        4,
        "a rectangle has four corners"
    );
    assert!(!r.pictures.corners.is_empty());
    let root = tempfile::tempdir().unwrap();
    let out = root.path().join("points");
    write_run_with(&r, &out, false, &ReportOptions::default()).unwrap();
    let img = image::open(out.join("frames/annotated/initial.png"))
        .unwrap()
        .to_rgb8();
    let c = ibvs::report::CORNER;
    // Outside the key (bottom right), where the corner colour also stands.
    let (w, h) = img.dimensions();
    let corner_pixels = img
        .enumerate_pixels()
        .filter(|(x, y, p)| (*x < w / 2 || *y < h - 120) && p.0 == [c.0, c.1, c.2])
        .count();
    assert!(corner_pixels > 20, "{corner_pixels} corner-marker pixels");
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(broken_links(&html, &out).is_empty());
}
