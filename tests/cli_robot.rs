//! `ibvs robot fk|ik|info`: JSON output, and one clear error (naming the file) for bad input.
// Index loops compare matrices entry by entry, as the library does.
#![allow(clippy::needless_range_loop)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

const UPJ: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/robots/motoman_upj.urdf");
const TILTED: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/tilted_arm.urdf");

fn ibvs(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ibvs"))
        .args(args)
        .output()
        .expect("run ibvs")
}

fn json(out: &Output) -> Value {
    assert!(
        out.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("stdout is one JSON object")
}

/// A failed run: non-zero exit, nothing on stdout, one error line on stderr (returned).
fn failure(out: &Output) -> String {
    assert!(!out.status.success(), "expected failure, got {:?}", out);
    assert!(
        out.stdout.is_empty(),
        "stdout: {}",
        String::from_utf8_lossy(&out.stdout)
    );
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "one error line: {err}");
    err
}

fn numbers(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

#[test]
fn fk_prints_position_rotation_and_jacobian() {
    let out = json(&ibvs(&[
        "robot",
        "fk",
        "--urdf",
        UPJ,
        "--tip",
        "flange",
        "--joints",
        "0,0,0,0,0,0",
    ]));
    let p = numbers(&out["position"]);
    assert!((p[0] - 0.5).abs() < 1e-12 && p[1].abs() < 1e-12 && (p[2] - 0.62).abs() < 1e-12);
    let rotation = out["rotation"].as_array().unwrap();
    assert_eq!(rotation.len(), 3);
    let jac = out["jacobian"].as_array().unwrap();
    assert_eq!(jac.len(), 6);
    assert!(jac.iter().all(|row| row.as_array().unwrap().len() == 6));
    assert_eq!(out.as_object().unwrap().len(), 3);

    // Degrees and radians give the same pose; values match the library (up to the last bit,
    // which serde_json's default float parser may not restore).
    let deg = json(&ibvs(&[
        "robot",
        "fk",
        "--urdf",
        UPJ,
        "--tip",
        "tool0",
        "--degrees",
        "--joints",
        "10,-20,30,-40,50,-60",
    ]));
    let q: Vec<f64> = [10.0f64, -20.0, 30.0, -40.0, 50.0, -60.0]
        .iter()
        .map(|d| d.to_radians())
        .collect();
    let chain = ibvs::robot::Chain::from_urdf_file(UPJ, "base_link", "tool0").unwrap();
    let kin = chain.fk_with_jacobians(&q).unwrap();
    let (pose, jac) = (kin.pose, kin.jacobian);
    let p = numbers(&deg["position"]);
    for i in 0..3 {
        assert!((p[i] - pose.translation.vector[i]).abs() < 1e-15);
        let row = numbers(&deg["rotation"][i]);
        for j in 0..3 {
            assert!((row[j] - pose.rotation.to_rotation_matrix()[(i, j)]).abs() < 1e-15);
        }
    }
    for i in 0..6 {
        let row = numbers(&deg["jacobian"][i]);
        for j in 0..6 {
            assert!((row[j] - jac[(i, j)]).abs() < 1e-15);
        }
    }
}

#[test]
fn ik_round_trips_through_fk() {
    let out = json(&ibvs(&[
        "robot",
        "ik",
        "--urdf",
        UPJ,
        "--tip",
        "camera_optical_frame",
        "--position",
        "0.4,-0.1,0.3",
        "--rpy",
        "3.141592653589793,0,0.5",
    ]));
    assert!(out["position_residual"].as_f64().unwrap() <= 1e-9);
    assert!(out["rotation_residual"].as_f64().unwrap() <= 1e-9);
    let q = numbers(&out["joints"]);
    assert_eq!(q.len(), 6);
    let joints = q
        .iter()
        .map(|v| v.to_string())
        .collect::<Vec<_>>()
        .join(",");
    let fk = json(&ibvs(&[
        "robot",
        "fk",
        "--urdf",
        UPJ,
        "--tip",
        "camera_optical_frame",
        "--joints",
        &joints,
    ]));
    let p = numbers(&fk["position"]);
    assert!((p[0] - 0.4).abs() < 1e-9 && (p[1] + 0.1).abs() < 1e-9 && (p[2] - 0.3).abs() < 1e-9);
    // Optical axis straight down.
    assert!((fk["rotation"][2][2].as_f64().unwrap() + 1.0).abs() < 1e-9);
}

#[test]
fn info_lists_joints_types_axes_and_limits() {
    let out = json(&ibvs(&["robot", "info", "--urdf", UPJ]));
    assert_eq!(out["root"], "base_link");
    let joints = out["joints"].as_array().unwrap();
    assert_eq!(joints.len(), 9);
    assert_eq!(joints[0]["name"], "joint_1_s");
    assert_eq!(joints[0]["type"], "revolute");
    assert_eq!(numbers(&joints[0]["axis"]), [0.0, 0.0, 1.0]);
    assert!((joints[0]["upper"].as_f64().unwrap() - 170f64.to_radians()).abs() < 1e-12);
    assert_eq!(joints[8]["type"], "fixed");

    let out = json(&ibvs(&[
        "robot", "info", "--urdf", TILTED, "--tip", "tool_tip",
    ]));
    assert_eq!(out["dof"], 6);
    let pitch = out["joints"]
        .as_array()
        .unwrap()
        .iter()
        .find(|j| j["name"] == "pitch")
        .unwrap();
    assert_eq!(pitch["type"], "continuous");
    assert!(pitch["lower"].is_null() && pitch["upper"].is_null());
    let lift = out["joints"]
        .as_array()
        .unwrap()
        .iter()
        .find(|j| j["name"] == "lift")
        .unwrap();
    assert_eq!(lift["type"], "prismatic");
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn bad_urdfs_give_one_error_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let good = std::fs::read_to_string(UPJ).unwrap();
    let cases = [
        ("malformed.urdf", good.replace("</robot>", ""), "not a valid URDF"),
        (
            "missing_link.urdf",
            good.replace("<link name=\"link_3_u\"/>", ""),
            "names child link `link_3_u`, which does not exist",
        ),
        (
            "missing_joint.urdf",
            good.replacen("<joint name=\"joint_3_u\"", "<joint_removed name=\"joint_3_u\"", 1)
                .replacen(
                    "<limit lower=\"-1.2217304763960306\" upper=\"3.3161255787892263\" effort=\"0\" velocity=\"3.3161255787892263\"/>\n  </joint>",
                    "</joint_removed>",
                    1,
                ),
            "more than one tree",
        ),
        (
            "loop.urdf",
            good.replace(
                "</robot>",
                "<joint name=\"loop\" type=\"fixed\"><parent link=\"tool0\"/><child link=\"link_2_l\"/></joint></robot>",
            ),
            "closed kinematic loop at link `link_2_l`",
        ),
        (
            "mimic.urdf",
            good.replace(
                "<axis xyz=\"0 1 0\"/>\n    <limit lower=\"-1.2217304763960306\"",
                "<axis xyz=\"0 1 0\"/><mimic joint=\"joint_2_l\"/>\n    <limit lower=\"-1.2217304763960306\"",
            ),
            "joint `joint_3_u` on the chain mimics joint `joint_2_l`",
        ),
    ];
    for (name, text, message) in cases {
        assert_ne!(text, good, "{name}: the fixture edit must apply");
        let path = write(dir.path(), name, &text);
        let p = path.to_str().unwrap();
        let err = failure(&ibvs(&[
            "robot",
            "fk",
            "--urdf",
            p,
            "--tip",
            "tool0",
            "--joints",
            "0,0,0,0,0,0",
        ]));
        assert!(err.contains(p), "{name}: {err}");
        assert!(err.contains(message), "{name}: {err}");
    }
    let err = failure(&ibvs(&["robot", "info", "--urdf", "/no/such/robot.urdf"]));
    assert!(err.contains("/no/such/robot.urdf: cannot read"), "{err}");
}

#[test]
fn bad_arguments_give_one_error_naming_the_file() {
    let err = failure(&ibvs(&[
        "robot", "fk", "--urdf", UPJ, "--tip", "nowhere", "--joints", "0",
    ]));
    assert!(
        err.contains(UPJ) && err.contains("no link named `nowhere`"),
        "{err}"
    );

    let err = failure(&ibvs(&[
        "robot", "fk", "--urdf", UPJ, "--root", "tool0", "--tip", "link_2_l", "--joints", "0,0",
    ]));
    assert!(
        err.contains(UPJ) && err.contains("is not below root link `tool0`"),
        "{err}"
    );

    let err = failure(&ibvs(&[
        "robot",
        "fk",
        "--urdf",
        UPJ,
        "--tip",
        "tool0",
        "--joints",
        "0,0,0,0,0",
    ]));
    assert!(
        err.contains(UPJ) && err.contains("expected 6 joint values"),
        "{err}"
    );
    assert!(err.contains("got 5"), "{err}");

    let err = failure(&ibvs(&[
        "robot",
        "fk",
        "--urdf",
        UPJ,
        "--tip",
        "tool0",
        "--joints",
        "0,0,x,0,0,0",
    ]));
    assert!(
        err.contains("--joints: item 3 `x` is not a number"),
        "{err}"
    );

    let err = failure(&ibvs(&[
        "robot",
        "ik",
        "--urdf",
        UPJ,
        "--tip",
        "tool0",
        "--position",
        "2,0,0.5",
        "--rpy",
        "0,0,0",
    ]));
    assert!(err.contains(UPJ) && err.contains("unreachable"), "{err}");

    let err = failure(&ibvs(&[
        "robot",
        "ik",
        "--urdf",
        UPJ,
        "--tip",
        "tool0",
        "--position",
        "0.4,0",
        "--rpy",
        "0,0,0",
    ]));
    assert!(err.contains("--position: expected 3"), "{err}");

    let err = failure(&ibvs(&[
        "robot",
        "ik",
        "--urdf",
        UPJ,
        "--tip",
        "tool0",
        "--position",
        "0.4,0,0.4",
        "--rpy",
        "0,0,0",
        "--seed",
        "0,0",
    ]));
    assert!(
        err.contains(UPJ) && err.contains("expected 6 joint values"),
        "{err}"
    );
}
