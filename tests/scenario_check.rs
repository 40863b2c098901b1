//! `scenario check` (`ibvs::sim::run::check`) says ok exactly when a run gets past its set-up and
//! its first frame: each broken variant of task1 is refused by both, with the same cause, and
//! the intact one passes both.

use ibvs::fast::FastExtractor;
use ibvs::sim::run::check;
use ibvs::sim::{RunOptions, Scenario, SimError, simulate};

/// Task1 with `from` replaced by `to` (which must occur), written into `dir`.
fn variant(dir: &std::path::Path, name: &str, from: &str, to: &str) -> std::path::PathBuf {
    let task1 = ibvs::sim::BUILTIN
        .iter()
        .find(|(n, _)| *n == "task1")
        .unwrap()
        .1;
    assert!(task1.contains(from), "{name}: task1 no longer has {from:?}");
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, task1.replacen(from, to, 1)).unwrap();
    path
}

/// What a run does with the scenario, one iteration: `Ok(())` when it simulated a frame
/// without stopping on it (other than by converging), else why not.
fn run_once(path: &std::path::Path) -> Result<(), String> {
    let sc = Scenario::load(path.to_str().unwrap()).map_err(|e| e.to_string())?;
    let mut ex = FastExtractor::with_params(sc.vision);
    let opts = RunOptions {
        max_iterations: Some(1),
        skip_frames: true,
    };
    let r = simulate(&sc, &mut ex, &opts, &mut |_, _, _| {}).map_err(|e| ibvs::error_chain(&e))?;
    if r.iterations == 0 && !r.converged {
        return Err(r.reason.detail);
    }
    Ok(())
}

fn check_file(path: &std::path::Path) -> Result<(), SimError> {
    let sc = Scenario::load(path.to_str().unwrap())?;
    let mut ex = FastExtractor::with_params(sc.vision);
    check(&sc, &mut ex)
}

#[test]
fn check_is_ok_exactly_when_a_run_gets_past_its_set_up() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let upj = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/robots/motoman_upj.urdf"
    ))
    .unwrap();
    // A second parent for the flange closes a loop.
    let cyclic = upj.replacen(
        "</robot>",
        r#"<joint name="loop" type="fixed"><parent link="base_link"/><child link="flange"/></joint></robot>"#,
        1,
    );
    std::fs::write(d.join("cyclic.urdf"), cyclic).unwrap();
    let n = 30_000;
    let nested = upj.replacen(
        "</robot>",
        &format!("{}{}</robot>", "<g>".repeat(n), "</g>".repeat(n)),
        1,
    );
    std::fs::write(d.join("nested.urdf"), nested).unwrap();
    let urdf = r#"urdf = "builtin:motoman_upj""#;
    let camera = "camera = { position = [0.5993, -0.0812, 0.4207], rpy_deg = [180.0, 0.0, 0.94] }";
    // (name, from, to, what the error says)
    let cases = [
        ("intact", urdf, urdf, ""),
        (
            "missing-urdf",
            urdf,
            r#"urdf = "no/such/robot.urdf""#,
            "no/such/robot.urdf",
        ),
        (
            "cyclic-urdf",
            urdf,
            r#"urdf = "cyclic.urdf""#,
            "cyclic.urdf",
        ),
        (
            "nested-urdf",
            urdf,
            r#"urdf = "nested.urdf""#,
            "XML nesting depth",
        ),
        (
            "unknown-tip",
            r#"tip = "camera_optical_frame""#,
            r#"tip = "nowhere""#,
            "nowhere",
        ),
        (
            "joint-count",
            camera,
            "joints_deg = [0.0, 10.0, 0.0]",
            "initial.joints_deg",
        ),
        (
            "unreachable-start",
            camera,
            "camera = { position = [5.0, 4.0, 3.0], rpy_deg = [180.0, 0.0, 0.94] }",
            "initial camera pose is not reachable",
        ),
        (
            "target-behind-camera",
            camera,
            "camera = { position = [0.5993, -0.0812, 0.4207], rpy_deg = [0.0, 0.0, 0.94] }",
            "behind the camera",
        ),
        (
            "target-out-of-view",
            camera,
            "camera = { position = [0.5993, -0.0812, 0.4207], rpy_deg = [150.0, 0.0, 0.94] }",
            "object lost",
        ),
        (
            "target-unseen-when-taught",
            "gray = 40",
            "gray = 200",
            "teaching failed",
        ),
    ];
    for (name, from, to, says) in cases {
        let path = variant(d, name, from, to);
        let checked = check_file(&path).map_err(|e| ibvs::error_chain(&e));
        let ran = run_once(&path);
        assert_eq!(
            checked.is_ok(),
            ran.is_ok(),
            "{name}: check says {checked:?}, a run says {ran:?}"
        );
        assert_eq!(checked.is_ok(), name == "intact", "{name}: {checked:?}");
        if let Err(e) = checked {
            assert!(e.contains(says), "{name}: {e}");
        }
    }
}
