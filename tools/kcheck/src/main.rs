//! Cross-check of `ibvs robot fk` against an independent URDF implementation, openrr's `k`
//! crate: position, rotation and base-frame Jacobian on both fixtures and on randomly generated
//! (held-out) URDF chains at random joint values. Run by hand (see README.md beside this file);
//! exits non-zero if any entry differs by more than the tolerance.

use std::path::{Path, PathBuf};
use std::process::Command;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::Value;

const TOL: f64 = 1e-9;

struct Args {
    ibvs: PathBuf,
    repo: PathBuf,
    cases: usize,
    seed: u64,
}

fn parse_args() -> Args {
    let mut args = Args {
        ibvs: PathBuf::from("target/debug/ibvs"),
        repo: PathBuf::from("."),
        cases: 300,
        seed: 2026,
    };
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        let value = it
            .next()
            .unwrap_or_else(|| die(&format!("{flag} needs a value")));
        match flag.as_str() {
            "--ibvs" => args.ibvs = value.into(),
            "--repo" => args.repo = value.into(),
            "--cases" => {
                args.cases = value
                    .parse()
                    .unwrap_or_else(|_| die("--cases: not a number"))
            }
            "--seed" => {
                args.seed = value
                    .parse()
                    .unwrap_or_else(|_| die("--seed: not a number"))
            }
            _ => die(&format!(
                "unknown option {flag} (options: --ibvs --repo --cases --seed)"
            )),
        }
    }
    args
}

fn die(message: &str) -> ! {
    eprintln!("error: {message}");
    std::process::exit(2)
}

fn run_ibvs(ibvs: &Path, args: &[&str]) -> Value {
    let out = Command::new(ibvs)
        .args(args)
        .output()
        .unwrap_or_else(|e| die(&format!("cannot run {}: {e}", ibvs.display())));
    if !out.status.success() {
        die(&format!(
            "ibvs {args:?} failed: {}",
            String::from_utf8_lossy(&out.stderr)
        ));
    }
    serde_json::from_slice(&out.stdout).unwrap_or_else(|e| die(&format!("bad JSON: {e}")))
}

fn f(v: &Value) -> f64 {
    v.as_f64()
        .unwrap_or_else(|| die(&format!("not a number: {v}")))
}

/// `k`'s tip pose (row-major 4 x 4), base-frame Jacobian (6 x n) and joint names.
fn k_reference(xml: &str, tip: &str, q: &[f64]) -> ([[f64; 4]; 4], Vec<Vec<f64>>, Vec<String>) {
    let robot = urdf_rs::read_from_string(xml).unwrap_or_else(|e| die(&format!("k: {e}")));
    let tree: k::Chain<f64> = k::Chain::from(&robot);
    let end = tree
        .find_link(tip)
        .unwrap_or_else(|| die(&format!("k: no link {tip}")));
    let serial = k::SerialChain::from_end(end);
    serial.set_joint_positions_unchecked(q);
    serial.update_transforms();
    let t = serial.end_transform().to_homogeneous();
    let j = k::jacobian(&serial);
    let names = serial.iter_joints().map(|j| j.name.clone()).collect();
    (
        std::array::from_fn(|r| std::array::from_fn(|c| t[(r, c)])),
        (0..6)
            .map(|r| (0..j.ncols()).map(|c| j[(r, c)]).collect())
            .collect(),
        names,
    )
}

#[derive(Default)]
struct Tally {
    cases: usize,
    worst_position: f64,
    worst_rotation: f64,
    worst_jacobian: f64,
    failures: usize,
}

/// Runs `ibvs robot info` and `fk` on `path` for `samples` random joint vectors and compares.
fn check_file(
    args: &Args,
    path: &Path,
    tip: &str,
    samples: usize,
    rng: &mut ChaCha8Rng,
    tally: &mut Tally,
) {
    let p = path.to_str().unwrap_or_else(|| die("non-UTF-8 path"));
    let xml = std::fs::read_to_string(path).unwrap_or_else(|e| die(&format!("{p}: {e}")));
    let info = run_ibvs(&args.ibvs, &["robot", "info", "--urdf", p, "--tip", tip]);
    let names: Vec<String> = info["movable_joints"]
        .as_array()
        .unwrap_or_else(|| die("info: no movable_joints"))
        .iter()
        .map(|v| v.as_str().unwrap_or_default().to_string())
        .collect();
    let ranges: Vec<(f64, f64)> = info["joints"]
        .as_array()
        .unwrap_or_else(|| die("info: no joints"))
        .iter()
        .filter(|j| j["type"] != "fixed")
        .map(|j| match (j["lower"].as_f64(), j["upper"].as_f64()) {
            (Some(lo), Some(hi)) => (lo, hi),
            _ => (-6.0, 6.0),
        })
        .collect();
    for _ in 0..samples {
        let q: Vec<f64> = ranges
            .iter()
            .map(|&(lo, hi)| rng.gen_range(lo..=hi))
            .collect();
        let joints = q
            .iter()
            .map(|v| format!("{v:?}"))
            .collect::<Vec<_>>()
            .join(",");
        let out = run_ibvs(
            &args.ibvs,
            &[
                "robot", "fk", "--urdf", p, "--tip", tip, "--joints", &joints,
            ],
        );
        let (t, jac, k_names) = k_reference(&xml, tip, &q);
        if k_names != names {
            die(&format!(
                "{p}: joint order differs: ibvs {names:?}, k {k_names:?}"
            ));
        }
        let mut dp: f64 = 0.0;
        let mut dr: f64 = 0.0;
        let mut dj: f64 = 0.0;
        for r in 0..3 {
            dp = dp.max((f(&out["position"][r]) - t[r][3]).abs());
            for c in 0..3 {
                dr = dr.max((f(&out["rotation"][r][c]) - t[r][c]).abs());
            }
        }
        for r in 0..6 {
            for c in 0..q.len() {
                dj = dj.max((f(&out["jacobian"][r][c]) - jac[r][c]).abs());
            }
        }
        tally.cases += 1;
        tally.worst_position = tally.worst_position.max(dp);
        tally.worst_rotation = tally.worst_rotation.max(dr);
        tally.worst_jacobian = tally.worst_jacobian.max(dj);
        if dp > TOL || dr > TOL || dj > TOL {
            tally.failures += 1;
            eprintln!(
                "MISMATCH {p} tip {tip} q=[{joints}]: position {dp:e}, rotation {dr:e}, jacobian {dj:e}"
            );
        }
    }
}

/// A random serial chain of `n` joints (random types, origins, unnormalized axes) with a side
/// branch hanging off a random link.
fn random_urdf(rng: &mut ChaCha8Rng, n: usize) -> String {
    let mut s = String::from("<robot name=\"random\">\n");
    for i in 0..=n {
        s += &format!("<link name=\"l{i}\"/>\n");
    }
    s += "<link name=\"side0\"/><link name=\"side1\"/>\n";
    let mut movable = 0;
    for i in 0..n {
        let mut kind = ["revolute", "continuous", "prismatic", "fixed"][rng.gen_range(0..4)];
        if i == n - 1 && movable == 0 {
            kind = "revolute";
        }
        if kind != "fixed" {
            movable += 1;
        }
        s += &joint_xml(
            rng,
            &format!("j{i}"),
            kind,
            &format!("l{i}"),
            &format!("l{}", i + 1),
        );
    }
    let at = rng.gen_range(0..=n);
    s += &joint_xml(rng, "s0", "fixed", &format!("l{at}"), "side0");
    s += &joint_xml(rng, "s1", "revolute", "side0", "side1");
    s + "</robot>\n"
}

fn joint_xml(rng: &mut ChaCha8Rng, name: &str, kind: &str, parent: &str, child: &str) -> String {
    let mut v = |lo: f64, hi: f64| rng.gen_range(lo..hi);
    let xyz = [v(-0.4, 0.4), v(-0.4, 0.4), v(-0.4, 0.4)];
    let rpy = [v(-3.1, 3.1), v(-1.5, 1.5), v(-3.1, 3.1)];
    let axis = [v(-1.0, 1.0), v(-1.0, 1.0), v(-1.0, 1.0)];
    let lower = v(-3.0, 0.0);
    let upper = v(0.1, 3.0);
    format!(
        "<joint name=\"{name}\" type=\"{kind}\"><parent link=\"{parent}\"/><child link=\"{child}\"/>\
         <origin xyz=\"{:?} {:?} {:?}\" rpy=\"{:?} {:?} {:?}\"/><axis xyz=\"{:?} {:?} {:?}\"/>\
         <limit lower=\"{lower:?}\" upper=\"{upper:?}\" effort=\"1\" velocity=\"1\"/></joint>\n",
        xyz[0], xyz[1], xyz[2], rpy[0], rpy[1], rpy[2], axis[0], axis[1], axis[2]
    )
}

fn main() {
    let args = parse_args();
    let mut rng = ChaCha8Rng::seed_from_u64(args.seed);
    let mut fixtures = Tally::default();
    for (file, tip) in [
        ("robots/motoman_upj.urdf", "camera_optical_frame"),
        ("robots/motoman_upj.urdf", "link_4_r"),
        ("tests/data/tilted_arm.urdf", "tool_tip"),
        ("tests/data/tilted_arm.urdf", "mast_camera"),
    ] {
        check_file(
            &args,
            &args.repo.join(file),
            tip,
            100,
            &mut rng,
            &mut fixtures,
        );
    }
    let dir = std::env::temp_dir().join(format!("kcheck-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap_or_else(|e| die(&format!("{}: {e}", dir.display())));
    let mut random = Tally::default();
    for case in 0..args.cases {
        let n = rng.gen_range(1..=9);
        let path = dir.join(format!("random_{case}.urdf"));
        std::fs::write(&path, random_urdf(&mut rng, n)).unwrap_or_else(|e| die(&e.to_string()));
        check_file(&args, &path, &format!("l{n}"), 3, &mut rng, &mut random);
    }
    let _ = std::fs::remove_dir_all(&dir);
    for (name, t) in [("fixtures", &fixtures), ("random URDFs", &random)] {
        println!(
            "{name}: {} joint vectors, largest |ibvs - k|: position {:.2e} m, rotation {:.2e}, jacobian {:.2e}; {} over {TOL:e}",
            t.cases, t.worst_position, t.worst_rotation, t.worst_jacobian, t.failures
        );
    }
    if fixtures.failures + random.failures > 0 {
        std::process::exit(1);
    }
}
