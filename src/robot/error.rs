//! Errors of the robot model: every one names the input (file, chain, joint, value) at fault.

use thiserror::Error;

/// What is wrong with a URDF document (always reported with the file it came from).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum UrdfProblem {
    /// The file could not be read.
    #[error("cannot read the file: {0}")]
    Read(String),
    /// The XML is malformed or does not follow the URDF schema.
    #[error("not a valid URDF document: {0}")]
    Parse(String),
    /// The document is larger than a stated limit ([`crate::robot::MAX_URDF_BYTES`],
    /// [`crate::robot::MAX_URDF_DEPTH`], [`crate::robot::MAX_URDF_JOINTS`]); nothing is parsed.
    #[error("{what} {count} is above the limit of {max}")]
    TooLarge {
        /// What was counted (`file size in bytes`, `XML nesting depth`, `number of joints`).
        what: &'static str,
        /// The count (where counting stopped at the limit, one more than it).
        count: u64,
        /// The limit.
        max: u64,
    },
    /// The document has no `<link>` at all.
    #[error("the robot has no links")]
    NoLinks,
    /// Two links or two joints share one name.
    #[error("{kind} name `{name}` is used twice")]
    DuplicateName {
        /// `"link"` or `"joint"`.
        kind: &'static str,
        /// The repeated name.
        name: String,
    },
    /// A joint refers to a link that does not exist.
    #[error("joint `{joint}` names {role} link `{link}`, which does not exist")]
    MissingJointLink {
        /// The joint.
        joint: String,
        /// `"parent"` or `"child"`.
        role: &'static str,
        /// The link it names.
        link: String,
    },
    /// A link asked for by name (root, tip, or a link for forward kinematics) does not exist.
    #[error("no link named `{link}` (the links are: {known})")]
    MissingLink {
        /// The name asked for.
        link: String,
        /// The link names of the document, comma separated.
        known: String,
    },
    /// The joints do not form a tree: a link has two parents, or a chain of parents loops.
    #[error("closed kinematic loop at link `{link}`: {detail}")]
    ClosedLoop {
        /// A link on the loop.
        link: String,
        /// Which joints close it.
        detail: String,
    },
    /// The links form more than one tree.
    #[error(
        "the links form more than one tree (a joint connecting them is missing): root links {roots}"
    )]
    SeveralRoots {
        /// The parentless links, comma separated.
        roots: String,
    },
    /// The tip link is not a descendant of the root link.
    #[error("tip link `{tip}` is not below root link `{root}`")]
    TipNotBelowRoot {
        /// The root asked for.
        root: String,
        /// The tip asked for.
        tip: String,
    },
    /// There is no movable joint between the root and the tip.
    #[error("no movable joint between root `{root}` and tip `{tip}`")]
    NoMovableJoint {
        /// The root.
        root: String,
        /// The tip.
        tip: String,
    },
    /// A joint on the chain mimics another one; coupled joints are not supported.
    #[error("joint `{joint}` on the chain mimics joint `{leader}`: mimic joints are not supported")]
    MimicJoint {
        /// The mimic joint.
        joint: String,
        /// The joint it follows.
        leader: String,
    },
    /// A joint on the chain has a type other than revolute, continuous, prismatic or fixed.
    #[error(
        "joint `{joint}` on the chain has type {kind}, which is not supported (only revolute, continuous, prismatic and fixed)"
    )]
    UnsupportedJoint {
        /// The joint.
        joint: String,
        /// Its URDF type.
        kind: String,
    },
    /// A value of a joint (origin, axis, limit) is not usable.
    #[error("joint `{joint}`: {what}")]
    BadJointValue {
        /// The joint.
        joint: String,
        /// What is wrong, with the value.
        what: String,
    },
}

/// Errors of the robot model: loading, kinematics, resolved-rate control and inverse kinematics.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum RobotError {
    /// The URDF document is unusable.
    #[error("{origin}: {problem}")]
    Urdf {
        /// The file path (or `<string>` for an in-memory document).
        origin: String,
        /// What is wrong.
        problem: UrdfProblem,
    },
    /// The number of joint values does not match the chain.
    #[error("{chain}: expected {expected} joint values ({names}), got {got}")]
    JointCount {
        /// The chain, as `FILE (root -> tip)`.
        chain: String,
        /// The chain's number of movable joints.
        expected: usize,
        /// The number given.
        got: usize,
        /// The joint names, comma separated.
        names: String,
    },
    /// A joint value is NaN or infinite.
    #[error("{chain}: joint `{joint}` has the non-finite value {value}")]
    NonFiniteJoint {
        /// The chain.
        chain: String,
        /// The joint.
        joint: String,
        /// The value given.
        value: f64,
    },
    /// A joint value lies outside the joint's position limits.
    #[error("{chain}: joint `{joint}` = {value} is outside its limits [{lower}, {upper}]")]
    OutsideLimits {
        /// The chain.
        chain: String,
        /// The joint.
        joint: String,
        /// The value given.
        value: f64,
        /// Lower position limit.
        lower: f64,
        /// Upper position limit.
        upper: f64,
    },
    /// The link asked for is not on the chain.
    #[error("{chain}: link `{link}` is not on the chain (its links are: {known})")]
    LinkNotOnChain {
        /// The chain.
        chain: String,
        /// The link asked for.
        link: String,
        /// The chain's links, comma separated.
        known: String,
    },
    /// An input other than joint values (twist, target pose, time step) is NaN or infinite.
    #[error("{what} is not finite")]
    NonFinite {
        /// The input.
        what: String,
    },
    /// An option is out of its range.
    #[error("option {name} = {value}: {reason}")]
    InvalidOption {
        /// The option.
        name: &'static str,
        /// The value given.
        value: f64,
        /// The accepted range.
        reason: &'static str,
    },
    /// Inverse kinematics found no joint values within the limits that reach the target.
    #[error(
        "{chain}: the target pose is unreachable: best residual {position_residual:.3e} m, \
         {rotation_residual:.3e} rad after {attempts} starts (tolerances {position_tolerance:.1e} m, \
         {rotation_tolerance:.1e} rad)"
    )]
    Unreachable {
        /// The chain.
        chain: String,
        /// Distance between the best tip position found and the target (m).
        position_residual: f64,
        /// Rotation angle between the best tip orientation found and the target (rad).
        rotation_residual: f64,
        /// Number of starting points tried.
        attempts: usize,
        /// Position tolerance asked for (m).
        position_tolerance: f64,
        /// Rotation tolerance asked for (rad).
        rotation_tolerance: f64,
    },
}

/// Why the depth estimate of eq. 3.54 is undefined.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum DepthError {
    /// The camera pose has a NaN or infinite entry.
    #[error("the camera pose is not finite")]
    NonFinite,
    /// The camera origin is on or below the table plane `z = 0`.
    #[error("the camera is not above the table: height {height} m")]
    NotAboveTable {
        /// Height of the camera origin over the table (m).
        height: f64,
    },
    /// The optical axis is parallel to the table or points away from it.
    #[error(
        "the optical axis does not meet the table in front of the camera \
         (z component of the axis in the world frame: {axis_z})"
    )]
    AxisMissesTable {
        /// World z component of the optical axis (must be negative to meet the table).
        axis_z: f64,
    },
}
