//! A serial kinematic chain between a root link and a tip link, as loaded from a URDF.

use nalgebra::{Isometry3, Unit, Vector3};

use super::error::RobotError;

/// How a movable joint moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    /// Rotation about the axis, with position limits (rad).
    Revolute,
    /// Rotation about the axis, unlimited in position (rad).
    Continuous,
    /// Translation along the axis, with position limits (m).
    Prismatic,
}

impl JointKind {
    /// The URDF name of the type.
    pub fn urdf_name(self) -> &'static str {
        match self {
            JointKind::Revolute => "revolute",
            JointKind::Continuous => "continuous",
            JointKind::Prismatic => "prismatic",
        }
    }

    /// True for revolute and continuous joints (values in radians).
    pub fn is_rotational(self) -> bool {
        !matches!(self, JointKind::Prismatic)
    }
}

/// Position and velocity limits of a joint, in the joint's unit (rad or m, rad/s or m/s).
///
/// A continuous joint has `lower = -inf`, `upper = +inf`; a joint without a velocity limit
/// (only continuous joints may lack one) has `velocity = +inf`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimits {
    /// Lowest position.
    pub lower: f64,
    /// Highest position.
    pub upper: f64,
    /// Largest speed (positive).
    pub velocity: f64,
}

impl JointLimits {
    /// True when `value` is inside `[lower - tol, upper + tol]`.
    pub fn contains(&self, value: f64, tol: f64) -> bool {
        value >= self.lower - tol && value <= self.upper + tol
    }
}

/// One movable joint of a chain.
#[derive(Debug, Clone, PartialEq)]
pub struct ChainJoint {
    /// URDF joint name.
    pub name: String,
    /// Revolute, continuous or prismatic.
    pub kind: JointKind,
    /// Pose of the joint frame in the moving frame of the previous movable joint (or the
    /// root link for the first one) at zero joint value; fixed joints in between are folded in.
    pub origin: Isometry3<f64>,
    /// Unit joint axis, in the joint frame.
    pub axis: Unit<Vector3<f64>>,
    /// Position and velocity limits.
    pub limits: JointLimits,
}

impl ChainJoint {
    /// Motion of the joint frame's child side for joint value `q` (rotation about or
    /// translation along the axis).
    pub fn motion(&self, q: f64) -> Isometry3<f64> {
        match self.kind {
            JointKind::Revolute | JointKind::Continuous => {
                Isometry3::rotation(self.axis.into_inner() * q)
            }
            JointKind::Prismatic => {
                Isometry3::translation(self.axis.x * q, self.axis.y * q, self.axis.z * q)
            }
        }
    }
}

/// A link on the chain and where it sits relative to the movable joints.
#[derive(Debug, Clone, PartialEq)]
pub struct ChainLink {
    /// URDF link name.
    pub name: String,
    /// Number of movable joints between the root and this link.
    pub joints_above: usize,
    /// Pose of the link in the moving frame of the last movable joint above it (or in the root
    /// frame when `joints_above == 0`).
    pub offset: Isometry3<f64>,
}

/// A serial chain from a root link to a tip link: its movable joints in order from the root.
///
/// Build one with [`Chain::from_urdf_file`], [`Chain::from_urdf_str`] or
/// [`super::UrdfTree::chain`]. Joint values are in radians (revolute, continuous) and metres
/// (prismatic), in chain order ([`Chain::joint_names`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Chain {
    pub(crate) origin: String,
    pub(crate) root: String,
    pub(crate) tip: String,
    pub(crate) joints: Vec<ChainJoint>,
    pub(crate) links: Vec<ChainLink>,
}

impl Chain {
    /// Number of movable joints.
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// The root link (the base frame of every pose and Jacobian).
    pub fn root(&self) -> &str {
        &self.root
    }

    /// The tip link.
    pub fn tip(&self) -> &str {
        &self.tip
    }

    /// The file the chain was loaded from (or `<string>`).
    pub fn origin(&self) -> &str {
        &self.origin
    }

    /// The movable joints, from the root to the tip.
    pub fn joints(&self) -> &[ChainJoint] {
        &self.joints
    }

    /// The movable joint names, in the order of the joint values.
    pub fn joint_names(&self) -> Vec<&str> {
        self.joints.iter().map(|j| j.name.as_str()).collect()
    }

    /// The joint limits, in the order of the joint values.
    pub fn limits(&self) -> Vec<JointLimits> {
        self.joints.iter().map(|j| j.limits).collect()
    }

    /// The links on the chain, from the root to the tip.
    pub fn links(&self) -> &[ChainLink] {
        &self.links
    }

    /// `FILE (root -> tip)`: how errors name the chain.
    pub fn describe(&self) -> String {
        format!("{} ({} -> {})", self.origin, self.root, self.tip)
    }

    /// Checks the number of joint values and that each is finite.
    pub fn check_joints(&self, q: &[f64]) -> Result<(), RobotError> {
        if q.len() != self.joints.len() {
            return Err(RobotError::JointCount {
                chain: self.describe(),
                expected: self.joints.len(),
                got: q.len(),
                names: self.joint_names().join(", "),
            });
        }
        for (joint, &value) in self.joints.iter().zip(q) {
            if !value.is_finite() {
                return Err(RobotError::NonFiniteJoint {
                    chain: self.describe(),
                    joint: joint.name.clone(),
                    value,
                });
            }
        }
        Ok(())
    }

    /// Checks [`Chain::check_joints`] and that every value is inside its position limits
    /// (within `tol`).
    pub fn check_within_limits(&self, q: &[f64], tol: f64) -> Result<(), RobotError> {
        self.check_joints(q)?;
        for (joint, &value) in self.joints.iter().zip(q) {
            if !joint.limits.contains(value, tol) {
                return Err(RobotError::OutsideLimits {
                    chain: self.describe(),
                    joint: joint.name.clone(),
                    value,
                    lower: joint.limits.lower,
                    upper: joint.limits.upper,
                });
            }
        }
        Ok(())
    }

    /// Clamps each value into its position limits.
    pub fn clamp_to_limits(&self, q: &mut [f64]) {
        for (joint, value) in self.joints.iter().zip(q.iter_mut()) {
            *value = value.clamp(joint.limits.lower, joint.limits.upper);
        }
    }
}
