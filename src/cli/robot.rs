//! `ibvs robot`: robot kinematics from a URDF: info, forward and inverse kinematics.
//!
//! Every subcommand prints one JSON object on stdout. Lengths are in metres; angles in radians
//! unless `--degrees` is given (it applies to revolute and continuous joint values and to rpy
//! angles; prismatic joint values stay in metres; the Jacobian is always per rad or per m).

use std::path::PathBuf;

use anyhow::{Context, bail};
use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use serde::Serialize;

use ibvs::robot::{Chain, IkOptions, JointLimits, PathJoint, UrdfTree, ik, rpy_rotation};

/// Arguments of `ibvs robot`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(subcommand)]
    command: Command,
}

#[derive(clap::Subcommand, Debug)]
enum Command {
    /// Forward kinematics: pose of the tip and the geometric Jacobian (base frame).
    Fk(FkArgs),
    /// Inverse kinematics: joint values that put the tip at a pose, with the residual.
    Ik(IkArgs),
    /// Lists the joints (types, axes, limits) of the robot or of one chain.
    Info(InfoArgs),
}

#[derive(clap::Args, Debug)]
struct ChainArgs {
    /// URDF file.
    #[arg(long)]
    urdf: PathBuf,
    /// Tip link of the chain.
    #[arg(long)]
    tip: String,
    /// Root link of the chain (default: the URDF's root link).
    #[arg(long)]
    root: Option<String>,
}

#[derive(clap::Args, Debug)]
struct FkArgs {
    #[command(flatten)]
    chain: ChainArgs,
    /// Joint values q1,...,qn in chain order (rad, or deg with --degrees; m for prismatic).
    #[arg(long, allow_hyphen_values = true)]
    joints: String,
    /// Revolute joint values are in degrees.
    #[arg(long)]
    degrees: bool,
}

#[derive(clap::Args, Debug)]
struct IkArgs {
    #[command(flatten)]
    chain: ChainArgs,
    /// Target tip position x,y,z in the root frame (m).
    #[arg(long, allow_hyphen_values = true)]
    position: String,
    /// Target tip orientation as URDF roll,pitch,yaw (rad, or deg with --degrees).
    #[arg(long, allow_hyphen_values = true)]
    rpy: String,
    /// Starting joint values q1,...,qn (default: zero, clamped into the limits).
    #[arg(long, allow_hyphen_values = true)]
    seed: Option<String>,
    /// Angles (rpy, seed, printed revolute joints) are in degrees.
    #[arg(long)]
    degrees: bool,
}

#[derive(clap::Args, Debug)]
struct InfoArgs {
    /// URDF file.
    #[arg(long)]
    urdf: PathBuf,
    /// Root link of the chain listed with --tip (default: the URDF's root link).
    #[arg(long, requires = "tip")]
    root: Option<String>,
    /// List only the chain from the root to this link (default: every joint of the file).
    #[arg(long)]
    tip: Option<String>,
}

/// Runs `ibvs robot`.
pub fn run(args: Args) -> anyhow::Result<()> {
    // Each subcommand builds its whole answer before anything is printed.
    let text = match args.command {
        Command::Fk(a) => fk(a)?,
        Command::Ik(a) => inverse(a)?,
        Command::Info(a) => info(a)?,
    };
    outln!("{text}")?;
    Ok(())
}

fn load(args: &ChainArgs) -> anyhow::Result<Chain> {
    let tree = UrdfTree::from_file(&args.urdf)?;
    let root = args.root.clone().unwrap_or_else(|| tree.root().to_string());
    Ok(tree.chain(&root, &args.tip)?)
}

/// Parses `a,b,c` into numbers; `flag` names the option in errors.
fn parse_list(flag: &str, text: &str) -> anyhow::Result<Vec<f64>> {
    text.split(',')
        .enumerate()
        .map(|(i, item)| {
            let item = item.trim();
            let value: f64 = item
                .parse()
                .with_context(|| format!("{flag}: item {} `{item}` is not a number", i + 1))?;
            if !value.is_finite() {
                bail!("{flag}: item {} `{item}` is not finite", i + 1);
            }
            Ok(value)
        })
        .collect()
}

fn parse_fixed<const N: usize>(flag: &str, text: &str) -> anyhow::Result<[f64; N]> {
    let values = parse_list(flag, text)?;
    values.as_slice().try_into().map_err(|_| {
        anyhow::anyhow!(
            "{flag}: expected {N} comma-separated numbers, got {}",
            values.len()
        )
    })
}

/// Converts revolute joint values from degrees (prismatic ones stay in metres).
fn joints_to_si(chain: &Chain, q: &mut [f64], degrees: bool) {
    if degrees {
        for (joint, value) in chain.joints().iter().zip(q.iter_mut()) {
            if joint.kind.is_rotational() {
                *value = value.to_radians();
            }
        }
    }
}

/// Refuses a result with a non-finite number: JSON would print it as `null`.
fn check_finite<'a>(
    cause: &str,
    what: &str,
    values: impl IntoIterator<Item = &'a f64>,
) -> anyhow::Result<()> {
    if let Some(v) = values.into_iter().find(|v| !v.is_finite()) {
        bail!("{cause}: the {what} is not finite ({v}): the values are too large to compute with");
    }
    Ok(())
}

#[derive(Serialize)]
struct FkOutput {
    position: [f64; 3],
    rotation: [[f64; 3]; 3],
    jacobian: Vec<Vec<f64>>,
}

fn fk(args: FkArgs) -> anyhow::Result<String> {
    let chain = load(&args.chain)?;
    let mut q = parse_list("--joints", &args.joints)?;
    chain.check_joints(&q)?;
    joints_to_si(&chain, &mut q, args.degrees);
    let kin = chain.fk_with_jacobians(&q)?;
    let (pose, jac) = (kin.pose, kin.jacobian);
    let r = pose.rotation.to_rotation_matrix();
    let t = pose.translation.vector;
    check_finite("--joints", "tip pose", t.iter().chain(r.matrix().iter()))?;
    check_finite("--joints", "Jacobian", jac.iter())?;
    let out = FkOutput {
        position: [t.x, t.y, t.z],
        rotation: std::array::from_fn(|i| std::array::from_fn(|j| r[(i, j)])),
        jacobian: (0..6)
            .map(|i| (0..jac.ncols()).map(|j| jac[(i, j)]).collect())
            .collect(),
    };
    Ok(serde_json::to_string_pretty(&out)?)
}

#[derive(Serialize)]
struct IkOutput {
    joint_names: Vec<String>,
    joints: Vec<f64>,
    position_residual: f64,
    rotation_residual: f64,
}

fn inverse(args: IkArgs) -> anyhow::Result<String> {
    let chain = load(&args.chain)?;
    let p = parse_fixed::<3>("--position", &args.position)?;
    let mut rpy = parse_fixed::<3>("--rpy", &args.rpy)?;
    if args.degrees {
        rpy = rpy.map(f64::to_radians);
    }
    let target = Isometry3::from_parts(
        Translation3::new(p[0], p[1], p[2]),
        UnitQuaternion::from_rotation_matrix(&rpy_rotation(rpy)),
    );
    let mut seed = match &args.seed {
        Some(text) => parse_list("--seed", text)?,
        None => vec![0.0; chain.dof()],
    };
    chain.check_joints(&seed)?;
    joints_to_si(&chain, &mut seed, args.degrees);
    let solution = ik(&chain, &target, &seed, &IkOptions::default())
        .with_context(|| format!("--position {} --rpy {}", args.position, args.rpy))?;
    check_finite(
        "--position/--rpy/--seed",
        "solution",
        solution
            .q
            .iter()
            .chain([&solution.position_residual, &solution.rotation_residual]),
    )?;
    let joints = chain
        .joints()
        .iter()
        .zip(solution.q.iter())
        .map(|(joint, &v)| {
            if args.degrees && joint.kind.is_rotational() {
                v.to_degrees()
            } else {
                v
            }
        })
        .collect();
    let out = IkOutput {
        joint_names: chain.joint_names().iter().map(|s| s.to_string()).collect(),
        joints,
        position_residual: solution.position_residual,
        rotation_residual: solution.rotation_residual,
    };
    Ok(serde_json::to_string_pretty(&out)?)
}

#[derive(Serialize)]
struct JointOutput {
    name: String,
    #[serde(rename = "type")]
    kind: &'static str,
    parent: String,
    child: String,
    xyz: [f64; 3],
    rpy: [f64; 3],
    #[serde(skip_serializing_if = "Option::is_none")]
    axis: Option<[f64; 3]>,
    /// `null` when unlimited (continuous joints).
    #[serde(skip_serializing_if = "Option::is_none")]
    lower: Option<Option<f64>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    upper: Option<Option<f64>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    velocity: Option<Option<f64>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    mimic: Option<String>,
}

fn finite(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

impl From<PathJoint> for JointOutput {
    fn from(j: PathJoint) -> Self {
        let limit = |f: fn(&JointLimits) -> f64| j.limits.as_ref().map(|l| finite(f(l)));
        JointOutput {
            kind: j.kind.urdf_name(),
            axis: j.axis,
            lower: limit(|l| l.lower),
            upper: limit(|l| l.upper),
            velocity: limit(|l| l.velocity),
            name: j.name,
            parent: j.parent,
            child: j.child,
            xyz: j.xyz,
            rpy: j.rpy,
            mimic: j.mimic,
        }
    }
}

#[derive(Serialize)]
struct InfoOutput {
    robot: String,
    file: String,
    root: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    tip: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    dof: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    movable_joints: Option<Vec<String>>,
    leaves: Vec<String>,
    joints: Vec<JointOutput>,
}

fn info(args: InfoArgs) -> anyhow::Result<String> {
    let tree = UrdfTree::from_file(&args.urdf)?;
    let root = args.root.clone().unwrap_or_else(|| tree.root().to_string());
    let leaves = tree.leaves().iter().map(|s| s.to_string()).collect();
    let out = match &args.tip {
        Some(tip) => {
            let chain = tree.chain(&root, tip)?;
            InfoOutput {
                robot: tree.name().to_string(),
                file: tree.origin().to_string(),
                root,
                tip: Some(tip.clone()),
                dof: Some(chain.dof()),
                movable_joints: Some(chain.joint_names().iter().map(|s| s.to_string()).collect()),
                leaves,
                joints: tree
                    .path_joints(chain.root(), tip)?
                    .into_iter()
                    .map(JointOutput::from)
                    .collect(),
            }
        }
        None => InfoOutput {
            robot: tree.name().to_string(),
            file: tree.origin().to_string(),
            root,
            tip: None,
            dof: None,
            movable_joints: None,
            leaves,
            joints: tree
                .all_joints()?
                .into_iter()
                .map(JointOutput::from)
                .collect(),
        },
    };
    Ok(serde_json::to_string_pretty(&out)?)
}
