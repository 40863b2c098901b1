//! The closed-loop simulator end to end: every built-in scenario converges through the real
//! front end, bad scenario files give one clear error, a lost target stops the loop safely.

use ibvs::backend::{self, BackendKind};
use ibvs::report::output::write_run;
use ibvs::sim::run::{RunResult, StopCause};
use ibvs::sim::{BUILTIN, RunOptions, Scenario, SimError, simulate};
use std::path::Path;

/// The CPU front end (`--backend cpu`), bit-exact with the reference.
fn extractor(sc: &Scenario) -> Box<dyn ibvs::vision::FeatureExtractor> {
    backend::open(BackendKind::Cpu, sc.vision)
        .unwrap()
        .extractor
}

fn run_scenario(sc: &Scenario) -> RunResult {
    let mut ex = extractor(sc);
    simulate(sc, ex.as_mut(), &RunOptions::default(), &mut |_, _, _| {})
        .unwrap_or_else(|e| panic!("{}: {e}", sc.name))
}

/// `f` over `items` on two threads (the machine running the suite has two cores), results in
/// the order of `items`.
fn on_two_threads<T: Sync, R: Send>(items: &[T], f: impl Fn(&T) -> R + Sync) -> Vec<R> {
    let next = std::sync::atomic::AtomicUsize::new(0);
    let results = std::sync::Mutex::new(Vec::new());
    std::thread::scope(|s| {
        for _ in 0..2 {
            s.spawn(|| {
                loop {
                    let i = next.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                    let Some(item) = items.get(i) else { break };
                    let r = f(item);
                    results.lock().unwrap().push((i, r));
                }
            });
        }
    });
    let mut results = results.into_inner().unwrap();
    results.sort_by_key(|(i, _)| *i);
    results.into_iter().map(|(_, r)| r).collect()
}

/// Thesis ch. 5 acceptance: every built-in scenario converges within 5 mm and 1 degree of the
/// taught pose, visiting stages 2, 3, 4 in order, and writes every output.
#[test]
fn every_builtin_scenario_converges_with_stages_in_order() {
    let names: Vec<&str> = BUILTIN.iter().map(|(n, _)| *n).collect();
    let results = on_two_threads(&names, |name| {
        let sc = Scenario::load(name).expect("built-in scenario parses");
        (name.to_string(), run_scenario(&sc))
    });
    assert_eq!(results.len(), names.len());
    let tmp = tempfile::tempdir().unwrap();
    let mut failures = Vec::new();
    for (name, r) in &results {
        let order: Vec<u8> = r.stages.iter().map(|s| s.stage).collect();
        let pe = r.final_pose_error;
        println!(
            "{name}: {:?} after {} iterations, stages {order:?}, pose error {:.3} mm {:.4} deg",
            r.reason.cause,
            r.iterations,
            pe.translation_m * 1e3,
            pe.rotation_deg
        );
        if !r.converged
            || order != vec![2, 3, 4]
            || pe.translation_m > 5e-3
            || pe.rotation_deg > 1.0
        {
            failures.push(format!("{name}: {} (stages {order:?})", r.reason.detail));
        }
        let out = tmp.path().join(name);
        write_run(r, &out, false).unwrap();
        for f in [
            "summary.json",
            "log.csv",
            "frames/taught.png",
            "frames/initial.png",
            "frames/final.png",
            "plots/errors.png",
            "plots/velocity.png",
            "plots/centroid.png",
            "plots/camera_path.png",
        ] {
            assert!(out.join(f).is_file(), "{name}: {f} missing");
        }
        let log = std::fs::read_to_string(out.join("log.csv")).unwrap();
        assert_eq!(
            log.lines().count() as u32,
            r.iterations + 1,
            "{name}: one row per iteration"
        );
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap())
                .unwrap();
        assert_eq!(summary["converged"], serde_json::Value::Bool(r.converged));
        assert!(summary["final_pose_error"]["translation_m"].is_number());
    }
    assert!(failures.is_empty(), "not converged: {failures:#?}");
}

/// One variation of a built-in scenario: what it changes, applied to the loaded scenario.
type Variation = (&'static str, &'static str, fn(&mut Scenario));

/// Issue acceptance: variations of the built-ins (other target tilts and turns, other starts),
/// none of them in `scenarios/`, converge within 5 mm and 1 degree with stages 2, 3, 4 in
/// order. `tests/cross/servo_variations.py` runs a larger set by hand.
#[test]
fn variations_of_the_builtins_converge() {
    fn start(sc: &mut Scenario) -> &mut ibvs::sim::scenario::PoseSpec {
        sc.initial
            .camera
            .as_mut()
            .expect("the built-ins start from a camera pose")
    }
    let variations: [Variation; 12] = [
        ("task1", "target tilted 10 deg more", |sc| {
            sc.target.pose.rpy_deg[1] -= 10.0
        }),
        ("task1", "target tilted 10 deg less", |sc| {
            sc.target.pose.rpy_deg[1] += 10.0
        }),
        ("task1", "start 4 cm higher", |sc| {
            start(sc).position[2] += 0.04
        }),
        ("task2", "target turned -25 deg", |sc| {
            sc.target.pose.rpy_deg[2] -= 25.0
        }),
        ("task3", "target tilted 10 deg less", |sc| {
            sc.target.pose.rpy_deg[0] += 10.0
        }),
        ("task3", "start turned -10 deg", |sc| {
            start(sc).rpy_deg[2] -= 10.0
        }),
        ("task4", "target tilted 10 deg less", |sc| {
            sc.target.pose.rpy_deg[0] -= 10.0
        }),
        ("task4", "start 4 cm higher", |sc| {
            start(sc).position[2] += 0.04
        }),
        ("robustness", "target tilted 15 deg about x", |sc| {
            sc.target.pose.rpy_deg[0] += 15.0
        }),
        ("dark", "start 2 cm along y", |sc| {
            start(sc).position[1] += 0.02
        }),
        ("speckles", "start pitched 5 deg", |sc| {
            start(sc).rpy_deg[1] += 5.0
        }),
        ("occlusion", "target tilted 5 deg less", |sc| {
            sc.target.pose.rpy_deg[1] += 5.0
        }),
    ];
    let failures: Vec<String> = on_two_threads(&variations, |(name, what, edit)| {
        let mut sc = Scenario::load(name).expect("built-in scenario parses");
        edit(&mut sc);
        let r = run_scenario(&sc);
        let order: Vec<u8> = r.stages.iter().map(|s| s.stage).collect();
        let pe = r.final_pose_error;
        println!(
            "{name}, {what}: {} iterations, stages {order:?}, {:.2} mm {:.3} deg",
            r.iterations,
            pe.translation_m * 1e3,
            pe.rotation_deg
        );
        let ok =
            r.converged && order == [2, 3, 4] && pe.translation_m <= 5e-3 && pe.rotation_deg <= 1.0;
        (!ok).then(|| {
            format!(
                "{name}, {what}: {} (stages {order:?}, {:.2} mm, {:.3} deg)",
                r.reason.detail,
                pe.translation_m * 1e3,
                pe.rotation_deg
            )
        })
    })
    .into_iter()
    .flatten()
    .collect();
    assert!(failures.is_empty(), "variations that failed: {failures:#?}");
}

fn task1_with(edit: impl FnOnce(&str) -> String) -> String {
    let text = BUILTIN.iter().find(|(n, _)| *n == "task1").unwrap().1;
    edit(text)
}

fn write(dir: &Path, name: &str, text: &str) -> std::path::PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn unknown_key_is_an_error_naming_file_and_key() {
    let dir = tempfile::tempdir().unwrap();
    let text = task1_with(|t| t.replace("[sim]\n", "[sim]\nstep_size = 0.1\n"));
    let p = write(dir.path(), "bad.toml", &text);
    let e = Scenario::from_file(&p).unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, SimError::Parse { .. }), "{msg}");
    assert!(
        msg.contains("bad.toml") && msg.contains("step_size"),
        "{msg}"
    );
}

#[test]
fn out_of_range_values_are_errors_naming_the_key() {
    let dir = tempfile::tempdir().unwrap();
    for (from, to, key) in [
        ("dt = 0.1", "dt = -0.1", "sim.dt"),
        ("focal = 1081.0", "focal = 0.0", "camera.focal"),
        ("width = 0.06", "width = -0.06", "target.shape.width"),
        ("[control]\n", "[control]\nc1 = -5.0\n", "control.c1"),
    ] {
        let text = task1_with(|t| t.replacen(from, to, 1));
        assert_ne!(text, task1_with(|t| t.to_string()), "{from} not in task1");
        let p = write(dir.path(), "range.toml", &text);
        let e = Scenario::from_file(&p).unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains("range.toml") && msg.contains(key),
            "{key}: {msg}"
        );
    }
}

#[test]
fn missing_file_is_an_error_naming_it() {
    let e = Scenario::load("no/such/scenario.toml").unwrap_err();
    assert!(e.to_string().contains("no/such/scenario.toml"), "{e}");
    let dir = tempfile::tempdir().unwrap();
    let text = task1_with(|t| t.replace("builtin:motoman_upj", "missing_robot.urdf"));
    let p = write(dir.path(), "robot.toml", &text);
    let sc = Scenario::from_file(&p).unwrap();
    let mut ex = extractor(&sc);
    let e = simulate(&sc, ex.as_mut(), &RunOptions::default(), &mut |_, _, _| {})
        .expect_err("a missing URDF is an error");
    assert!(e.to_string().contains("missing_robot.urdf"), "{e}");
}

/// A target that is out of the field of view stops the loop at once with the reason, and the
/// outputs of the stopped run are still written.
#[test]
fn target_out_of_view_stops_safely_with_the_reason() {
    let mut sc = Scenario::load("task1").unwrap();
    // Look at the table 0.25 m beside the target.
    let cam = sc.initial.camera.as_mut().unwrap();
    cam.position[1] += 0.25;
    let r = run_scenario(&sc);
    assert!(!r.converged);
    assert_eq!(r.reason.cause, StopCause::ObjectLost, "{}", r.reason.detail);
    assert!(
        r.reason.detail.contains("object lost"),
        "{}",
        r.reason.detail
    );
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("lost");
    write_run(&r, &out, false).unwrap();
    let summary = std::fs::read_to_string(out.join("summary.json")).unwrap();
    assert!(summary.contains("object_lost"), "{summary}");
}

fn ibvs(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_ibvs"))
        .args(args)
        .output()
        .expect("the ibvs binary runs")
}

#[test]
fn cli_lists_shows_and_runs_scenarios() {
    let list = ibvs(&["scenarios"]);
    assert!(list.status.success());
    let text = String::from_utf8_lossy(&list.stdout);
    for (name, _) in BUILTIN {
        assert!(text.contains(name), "{name} not listed: {text}");
    }
    let show = ibvs(&["scenario", "show", "task3"]);
    assert!(show.status.success());
    let file =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/task3.toml"));
    assert_eq!(String::from_utf8_lossy(&show.stdout), file.unwrap());

    // A run cut short by the cap still writes its outputs, says where, and exits non-zero.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("short");
    let o = out.to_str().unwrap();
    let r = ibvs(&[
        "run",
        "task1",
        "--out",
        o,
        "--backend",
        "cpu",
        "--max-iterations",
        "3",
    ]);
    assert!(!r.status.success());
    assert!(String::from_utf8_lossy(&r.stdout).contains("outputs written to"));
    assert!(String::from_utf8_lossy(&r.stderr).contains("iteration cap"));
    assert!(out.join("summary.json").is_file());
    // The folder now holds a run: a second run into it needs --overwrite.
    let again = ibvs(&["run", "task1", "--out", o, "--max-iterations", "3"]);
    assert!(String::from_utf8_lossy(&again.stderr).contains("--overwrite"));

    // An unknown scenario: one error naming it, no output folder.
    let bad = dir.path().join("bad");
    let e = ibvs(&["run", "no-such-scenario", "--out", bad.to_str().unwrap()]);
    assert!(!e.status.success());
    assert!(String::from_utf8_lossy(&e.stderr).contains("no-such-scenario"));
    assert!(!bad.exists());
}

/// `ibvs scenario check` runs everything `run` does before its loop (robot, tip, taught and
/// initial poses by IK, the taught view): each broken variant of task1 is refused with the key or
/// file that is wrong, and the intact one is `ok`.
#[test]
fn scenario_check_refuses_what_run_would_refuse() {
    let dir = tempfile::tempdir().unwrap();
    let shown = ibvs(&["scenario", "show", "task1"]);
    let task1 = String::from_utf8(shown.stdout).unwrap();
    let cases: [(&str, &str, &str, &str); 4] = [
        ("intact", "", "", "ok"),
        (
            "tip",
            "tip = \"camera_optical_frame\"",
            "tip = \"nowhere\"",
            "nowhere",
        ),
        (
            "unreachable",
            "camera = { position = [0.5993, -0.0812, 0.4207]",
            "camera = { position = [5.0, 4.0, 3.0]",
            "initial camera pose is not reachable",
        ),
        // The target as bright as the table: nothing to see at the taught pose.
        ("unseen", "gray = 40", "gray = 200", "teaching failed"),
    ];
    for (name, from, to, expect) in cases {
        let text = if from.is_empty() {
            task1.clone()
        } else {
            assert!(task1.contains(from), "{name}: task1 no longer has {from:?}");
            task1.replace(from, to)
        };
        let path = dir.path().join(format!("{name}.toml"));
        std::fs::write(&path, text).unwrap();
        let out = ibvs(&["scenario", "check", path.to_str().unwrap()]);
        let said = format!(
            "{}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
        assert_eq!(out.status.success(), name == "intact", "{name}: {said}");
        assert!(said.contains(expect), "{name}: {said}");
    }
}
