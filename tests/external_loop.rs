//! `examples/external_loop.rs` driven from outside as another simulator would drive it: frames
//! rendered here at the arm's pose, sent with the joints on its stdin, its joint rates
//! integrated here, until it says stop. Task 1 must converge as in `ibvs run task1`.

use ibvs::Scenario;
use ibvs::sim::{Scene, render};
use std::io::{BufRead, BufReader, Write};
use std::path::PathBuf;
use std::process::{Command, Stdio};

/// The example's binary, built if `cargo test` did not build the examples.
fn example() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    let dir = exe.parent().unwrap().parent().unwrap().join("examples");
    let bin = dir.join("external_loop");
    if !bin.exists() {
        let status = Command::new(env!("CARGO"))
            .args(["build", "--locked", "--example", "external_loop"])
            .status()
            .unwrap();
        assert!(status.success(), "building the example");
    }
    bin
}

#[test]
fn an_outside_loop_converges_on_task1_through_stdin_and_stdout() {
    let sc = Scenario::load("task1").unwrap();
    let chain = sc.chain().unwrap();
    let placement = sc.place(&chain).unwrap();
    let scene = Scene::from_scenario(&sc);
    let mut child = Command::new(example())
        .arg("task1")
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let mut to = child.stdin.take().unwrap();
    let mut from = BufReader::new(child.stdout.take().unwrap());
    let mut ask = |kind: &str, q: &[f64], it: u64| {
        let cam = chain.fk(q).unwrap();
        let frame = render(&scene, &cam, it).image;
        let joints: Vec<String> = q.iter().map(|x| format!("{x:.17e}")).collect();
        writeln!(
            to,
            "{kind} {} {} {}",
            frame.width(),
            frame.height(),
            joints.join(",")
        )
        .unwrap();
        to.write_all(frame.as_raw()).unwrap();
        to.flush().unwrap();
        let mut line = String::new();
        from.read_line(&mut line).unwrap();
        line.trim().to_string()
    };
    assert_eq!(ask("teach", &placement.q_taught, 0), "taught");
    let mut q = placement.q_initial.clone();
    let mut last = String::new();
    for it in 0..sc.sim.max_iterations {
        last = ask("step", &q, u64::from(it) + 1);
        let Some(rates) = last.strip_prefix("move ") else {
            break;
        };
        let qdot: Vec<f64> = rates.split(',').map(|x| x.parse().unwrap()).collect();
        assert_eq!(qdot.len(), q.len(), "{last}");
        for (qi, di) in q.iter_mut().zip(qdot) {
            *qi += di * sc.sim.dt;
        }
    }
    assert!(last.starts_with("stop Converged"), "{last}");
    let e = ibvs::sim::pose_error_nearest(&chain.fk(&q).unwrap(), &placement.taught_poses);
    assert!(e.translation_m < 5e-3 && e.rotation_deg < 1.0, "{e:?}");
    // End of input: the example ends.
    drop(to);
    assert!(child.wait().unwrap().success());
}
