//! URDF loading (`urdf-rs`): the link tree, checked, and serial chains cut out of it.
//!
//! Side branches (a gripper, a second sensor) are ignored: only the joints on the path from the
//! root to the tip become part of a [`Chain`]; fixed joints on that path are folded into the
//! origins of the movable ones.

use std::collections::HashMap;
use std::io::Read;
use std::path::Path;

use nalgebra::{Isometry3, Rotation3, Translation3, Unit, UnitQuaternion, Vector3};

use super::chain::{Chain, ChainJoint, ChainLink, JointKind, JointLimits};
use super::error::{RobotError, UrdfProblem};

/// The largest URDF file read, in bytes (64 MiB; a 100,000-joint chain takes about 17 MB).
pub const MAX_URDF_BYTES: u64 = 64 << 20;
/// The deepest XML nesting accepted (a URDF needs about 6: robot, link, visual, geometry, mesh).
/// The XML parser under `urdf-rs` recurses once per level, so depth is checked first.
pub const MAX_URDF_DEPTH: u64 = 100;
/// The most `<joint>` elements accepted, and `<link>` elements (one more).
pub const MAX_URDF_JOINTS: u64 = 100_000;

/// Links named in full in an error that lists them; the rest are counted.
const LISTED_LINKS: usize = 20;

/// Checks a URDF document's depth and joint and link counts with a streaming XML reader, before
/// the document is handed to the recursive parser.
fn check_size(xml: &str) -> Result<(), UrdfProblem> {
    use quick_xml::events::Event;
    let too_large = |what, count: u64, max| UrdfProblem::TooLarge { what, count, max };
    if xml.len() as u64 > MAX_URDF_BYTES {
        return Err(too_large(
            "file size in bytes",
            xml.len() as u64,
            MAX_URDF_BYTES,
        ));
    }
    // XML allows no NUL character anywhere; `urdf-rs` would ignore what follows one.
    if let Some(at) = xml.bytes().position(|b| b == 0) {
        return Err(UrdfProblem::Parse(format!(
            "a NUL byte at byte {at} (XML allows none)"
        )));
    }
    let mut reader = quick_xml::Reader::from_str(xml);
    let (mut depth, mut joints, mut links) = (0u64, 0u64, 0u64);
    // Whether the root element (`<robot>`) has been closed: after it, only comments,
    // processing instructions and white space may follow.
    let mut closed = false;
    loop {
        let at = reader.buffer_position();
        let event = reader
            .read_event()
            .map_err(|e| UrdfProblem::Parse(format!("{e} at byte {}", reader.error_position())))?;
        let after_root = |what: &str| {
            UrdfProblem::Parse(format!(
                "{what} at byte {at}, after the root element ended (one <robot> a file)"
            ))
        };
        let (start, name) = match &event {
            Event::Start(e) | Event::Empty(e) if closed => {
                return Err(after_root(&format!(
                    "an element <{}>",
                    String::from_utf8_lossy(e.name().as_ref()).escape_debug()
                )));
            }
            Event::Text(t) if closed && !t.iter().all(u8::is_ascii_whitespace) => {
                return Err(after_root("text"));
            }
            Event::CData(_) if closed => return Err(after_root("a CDATA section")),
            Event::Start(e) => (true, e.local_name()),
            Event::Empty(e) => {
                closed = depth == 0;
                (false, e.local_name())
            }
            Event::End(_) => {
                depth = depth.saturating_sub(1);
                closed = depth == 0;
                continue;
            }
            Event::Eof => return Ok(()),
            _ => continue,
        };
        if depth + 1 > MAX_URDF_DEPTH {
            return Err(too_large("XML nesting depth", depth + 1, MAX_URDF_DEPTH));
        }
        match name.as_ref() {
            b"joint" => joints += 1,
            b"link" => links += 1,
            _ => {}
        }
        if joints > MAX_URDF_JOINTS {
            return Err(too_large("number of joints", joints, MAX_URDF_JOINTS));
        }
        if links > MAX_URDF_JOINTS + 1 {
            return Err(too_large("number of links", links, MAX_URDF_JOINTS + 1));
        }
        if start {
            depth += 1;
        }
    }
}

/// Reads a URDF file as text, at most [`MAX_URDF_BYTES`] of it: a larger file, or an endless
/// stream, stops at the limit.
pub(crate) fn read_urdf_text(path: &Path) -> Result<String, UrdfProblem> {
    let read = |e: std::io::Error| UrdfProblem::Read(e.to_string());
    // Only a regular file: a FIFO without a writer would block, a device could be endless.
    let file = crate::files::open_regular(path).map_err(read)?;
    let mut bytes = Vec::new();
    file.take(MAX_URDF_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(read)?;
    if bytes.len() as u64 > MAX_URDF_BYTES {
        return Err(UrdfProblem::TooLarge {
            what: "file size in bytes",
            count: bytes.len() as u64,
            max: MAX_URDF_BYTES,
        });
    }
    String::from_utf8(bytes).map_err(|e| {
        UrdfProblem::Read(format!(
            "the file is not UTF-8 text (byte {})",
            e.utf8_error().valid_up_to()
        ))
    })
}

/// Type of a URDF joint as reported by [`UrdfTree::path_joints`] (fixed joints included).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PathJointKind {
    /// A movable joint.
    Movable(JointKind),
    /// A fixed joint.
    Fixed,
}

impl PathJointKind {
    /// The URDF name of the type.
    pub fn urdf_name(self) -> &'static str {
        match self {
            PathJointKind::Movable(kind) => kind.urdf_name(),
            PathJointKind::Fixed => "fixed",
        }
    }
}

/// A joint on the path from a root to a tip, as written in the URDF.
#[derive(Debug, Clone, PartialEq)]
pub struct PathJoint {
    /// Joint name.
    pub name: String,
    /// Joint type.
    pub kind: PathJointKind,
    /// Parent link.
    pub parent: String,
    /// Child link.
    pub child: String,
    /// `origin xyz` (m).
    pub xyz: [f64; 3],
    /// `origin rpy` (rad).
    pub rpy: [f64; 3],
    /// Unit axis in the joint frame (movable joints only).
    pub axis: Option<[f64; 3]>,
    /// Limits (movable joints only).
    pub limits: Option<JointLimits>,
    /// The joint this one mimics, if any.
    pub mimic: Option<String>,
}

/// A checked URDF link tree: one root, every link with at most one parent joint, no loops.
#[derive(Debug, Clone)]
pub struct UrdfTree {
    origin: String,
    robot: urdf_rs::Robot,
    /// Child link name -> index of its parent joint in `robot.joints`.
    parent_joint: HashMap<String, usize>,
    root: String,
}

impl UrdfTree {
    /// Reads and checks a URDF file. Errors name the file.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self, RobotError> {
        let path = path.as_ref();
        let origin = path.display().to_string();
        let fail = |problem| RobotError::Urdf {
            origin: origin.clone(),
            problem,
        };
        let text = read_urdf_text(path).map_err(fail)?;
        Self::from_str_named(&text, &origin)
    }

    /// Parses and checks a URDF document held in memory; errors name it `<string>`.
    pub fn from_urdf_str(xml: &str) -> Result<Self, RobotError> {
        Self::from_str_named(xml, "<string>")
    }

    /// Parses and checks a URDF document; `origin` names it in errors (a file path).
    ///
    /// The document is first checked against [`MAX_URDF_BYTES`], [`MAX_URDF_DEPTH`] and
    /// [`MAX_URDF_JOINTS`]; loading takes time linear in its size.
    pub fn from_str_named(xml: &str, origin: &str) -> Result<Self, RobotError> {
        let fail = |problem| RobotError::Urdf {
            origin: origin.to_string(),
            problem,
        };
        check_size(xml).map_err(fail)?;
        let robot =
            urdf_rs::read_from_string(xml).map_err(|e| fail(UrdfProblem::Parse(e.to_string())))?;
        if robot.links.is_empty() {
            return Err(fail(UrdfProblem::NoLinks));
        }
        let mut links: HashMap<&str, ()> = HashMap::new();
        for link in &robot.links {
            if links.insert(link.name.as_str(), ()).is_some() {
                return Err(fail(UrdfProblem::DuplicateName {
                    kind: "link",
                    name: link.name.clone(),
                }));
            }
        }
        let mut joint_names: HashMap<&str, ()> = HashMap::new();
        let mut parent_joint: HashMap<String, usize> = HashMap::new();
        for (index, joint) in robot.joints.iter().enumerate() {
            if joint_names.insert(joint.name.as_str(), ()).is_some() {
                return Err(fail(UrdfProblem::DuplicateName {
                    kind: "joint",
                    name: joint.name.clone(),
                }));
            }
            for (role, link) in [("parent", &joint.parent.link), ("child", &joint.child.link)] {
                if !links.contains_key(link.as_str()) {
                    return Err(fail(UrdfProblem::MissingJointLink {
                        joint: joint.name.clone(),
                        role,
                        link: link.clone(),
                    }));
                }
            }
            if joint.parent.link == joint.child.link {
                return Err(fail(UrdfProblem::ClosedLoop {
                    link: joint.child.link.clone(),
                    detail: format!("joint `{}` connects the link to itself", joint.name),
                }));
            }
            if let Some(&other) = parent_joint.get(&joint.child.link) {
                return Err(fail(UrdfProblem::ClosedLoop {
                    link: joint.child.link.clone(),
                    detail: format!(
                        "it is the child of both joint `{}` and joint `{}`",
                        robot.joints[other].name, joint.name
                    ),
                }));
            }
            parent_joint.insert(joint.child.link.clone(), index);
        }
        // With at most one parent per link, a loop shows up as a parent walk that never ends.
        // Each walk stops at the first link already known to reach a root, so every link is
        // visited a bounded number of times: linear in the number of links.
        let mut reaches_root: HashMap<&str, bool> = HashMap::with_capacity(robot.links.len());
        let mut walk: Vec<&str> = Vec::new();
        for link in &robot.links {
            let mut current = link.name.as_str();
            walk.clear();
            let ok = loop {
                if let Some(&known) = reaches_root.get(current) {
                    break known;
                }
                if walk.len() > robot.joints.len() {
                    break false;
                }
                walk.push(current);
                match parent_joint.get(current) {
                    Some(&j) => current = robot.joints[j].parent.link.as_str(),
                    None => break true,
                }
            };
            for &l in &walk {
                reaches_root.insert(l, ok);
            }
            if !ok {
                return Err(fail(UrdfProblem::ClosedLoop {
                    link: link.name.clone(),
                    detail: "following the parent joints from it never reaches a root link"
                        .to_string(),
                }));
            }
        }
        let roots: Vec<&str> = robot
            .links
            .iter()
            .map(|l| l.name.as_str())
            .filter(|name| !parent_joint.contains_key(*name))
            .collect();
        if roots.len() != 1 {
            return Err(fail(UrdfProblem::SeveralRoots {
                roots: roots.join(", "),
            }));
        }
        let root = roots[0].to_string();
        Ok(Self {
            origin: origin.to_string(),
            robot,
            parent_joint,
            root,
        })
    }

    /// The robot's name attribute.
    pub fn name(&self) -> &str {
        &self.robot.name
    }

    /// The file the tree was read from (or `<string>`).
    pub fn origin(&self) -> &str {
        &self.origin
    }

    /// The root link (the one link without a parent joint).
    pub fn root(&self) -> &str {
        &self.root
    }

    /// Links without children, in document order.
    pub fn leaves(&self) -> Vec<&str> {
        let parents: std::collections::HashSet<&str> = self
            .robot
            .joints
            .iter()
            .map(|j| j.parent.link.as_str())
            .collect();
        self.robot
            .links
            .iter()
            .map(|l| l.name.as_str())
            .filter(|name| !parents.contains(name))
            .collect()
    }

    fn fail(&self, problem: UrdfProblem) -> RobotError {
        RobotError::Urdf {
            origin: self.origin.clone(),
            problem,
        }
    }

    fn check_link(&self, link: &str) -> Result<(), RobotError> {
        if self.robot.links.iter().any(|l| l.name == link) {
            return Ok(());
        }
        let links = &self.robot.links;
        let mut known: Vec<&str> = links
            .iter()
            .take(LISTED_LINKS)
            .map(|l| l.name.as_str())
            .collect();
        let more = format!("and {} more", links.len().saturating_sub(LISTED_LINKS));
        if links.len() > LISTED_LINKS {
            known.push(&more);
        }
        Err(self.fail(UrdfProblem::MissingLink {
            link: link.to_string(),
            known: known.join(", "),
        }))
    }

    /// Indices of the joints from `root` down to `tip`, checked.
    fn path(&self, root: &str, tip: &str) -> Result<Vec<usize>, RobotError> {
        self.check_link(root)?;
        self.check_link(tip)?;
        let mut path = Vec::new();
        let mut current = tip;
        while current != root {
            match self.parent_joint.get(current) {
                Some(&j) => {
                    path.push(j);
                    current = self.robot.joints[j].parent.link.as_str();
                }
                None => {
                    return Err(self.fail(UrdfProblem::TipNotBelowRoot {
                        root: root.to_string(),
                        tip: tip.to_string(),
                    }));
                }
            }
        }
        path.reverse();
        Ok(path)
    }

    /// The joints on the path from `root` to `tip` as written in the file (fixed ones too),
    /// each checked as [`UrdfTree::chain`] checks it.
    pub fn path_joints(&self, root: &str, tip: &str) -> Result<Vec<PathJoint>, RobotError> {
        let mut out = Vec::new();
        for j in self.path(root, tip)? {
            self.check_not_mimic(&self.robot.joints[j])?;
            out.push(self.describe_joint(j)?);
        }
        Ok(out)
    }

    /// Every joint of the document, in document order, each checked (mimic joints allowed).
    pub fn all_joints(&self) -> Result<Vec<PathJoint>, RobotError> {
        (0..self.robot.joints.len())
            .map(|j| self.describe_joint(j))
            .collect()
    }

    fn describe_joint(&self, j: usize) -> Result<PathJoint, RobotError> {
        let joint = &self.robot.joints[j];
        let parsed = self.parse_joint(joint)?;
        Ok(PathJoint {
            name: joint.name.clone(),
            kind: match &parsed.1 {
                Some(m) => PathJointKind::Movable(m.kind),
                None => PathJointKind::Fixed,
            },
            parent: joint.parent.link.clone(),
            child: joint.child.link.clone(),
            xyz: joint.origin.xyz.0,
            rpy: joint.origin.rpy.0,
            axis: parsed.1.as_ref().map(|m| [m.axis.x, m.axis.y, m.axis.z]),
            limits: parsed.1.as_ref().map(|m| m.limits),
            mimic: joint.mimic.as_ref().map(|m| m.joint.clone()),
        })
    }

    /// Cuts the serial chain from `root` down to `tip` out of the tree.
    ///
    /// Errors: unknown link, tip not below root, a mimic or unsupported (floating, planar)
    /// joint on the path, a bad origin/axis/limit, no movable joint.
    pub fn chain(&self, root: &str, tip: &str) -> Result<Chain, RobotError> {
        let mut joints: Vec<ChainJoint> = Vec::new();
        let mut links = vec![ChainLink {
            name: root.to_string(),
            joints_above: 0,
            offset: Isometry3::identity(),
        }];
        // Pose of the current link in the moving frame of the last movable joint (or root).
        let mut pending = Isometry3::identity();
        for j in self.path(root, tip)? {
            let joint = &self.robot.joints[j];
            self.check_not_mimic(joint)?;
            let (origin, movable) = self.parse_joint(joint)?;
            match movable {
                Some(m) => {
                    joints.push(ChainJoint {
                        name: joint.name.clone(),
                        kind: m.kind,
                        origin: pending * origin,
                        axis: m.axis,
                        limits: m.limits,
                    });
                    pending = Isometry3::identity();
                }
                None => pending *= origin,
            }
            links.push(ChainLink {
                name: joint.child.link.clone(),
                joints_above: joints.len(),
                offset: pending,
            });
        }
        if joints.is_empty() {
            return Err(self.fail(UrdfProblem::NoMovableJoint {
                root: root.to_string(),
                tip: tip.to_string(),
            }));
        }
        Ok(Chain {
            origin: self.origin.clone(),
            root: root.to_string(),
            tip: tip.to_string(),
            joints,
            links,
        })
    }

    /// Mimic joints cannot be part of a chain: their value is tied to another joint's.
    fn check_not_mimic(&self, joint: &urdf_rs::Joint) -> Result<(), RobotError> {
        match &joint.mimic {
            Some(mimic) => Err(self.fail(UrdfProblem::MimicJoint {
                joint: joint.name.clone(),
                leader: mimic.joint.clone(),
            })),
            None => Ok(()),
        }
    }

    /// Checks one joint: its origin, and for a movable joint its kind, axis and limits.
    fn parse_joint(
        &self,
        joint: &urdf_rs::Joint,
    ) -> Result<(Isometry3<f64>, Option<Movable>), RobotError> {
        let bad = |what: String| {
            self.fail(UrdfProblem::BadJointValue {
                joint: joint.name.clone(),
                what,
            })
        };
        let xyz = joint.origin.xyz.0;
        let rpy = joint.origin.rpy.0;
        if xyz.iter().chain(rpy.iter()).any(|v| !v.is_finite()) {
            return Err(bad(format!("origin xyz {xyz:?} rpy {rpy:?} is not finite")));
        }
        let origin = Isometry3::from_parts(
            Translation3::new(xyz[0], xyz[1], xyz[2]),
            UnitQuaternion::from_rotation_matrix(&rpy_rotation(rpy)),
        );
        let kind = match joint.joint_type {
            urdf_rs::JointType::Fixed => return Ok((origin, None)),
            urdf_rs::JointType::Revolute => JointKind::Revolute,
            urdf_rs::JointType::Continuous => JointKind::Continuous,
            urdf_rs::JointType::Prismatic => JointKind::Prismatic,
            ref other => {
                return Err(self.fail(UrdfProblem::UnsupportedJoint {
                    joint: joint.name.clone(),
                    kind: format!("{other:?}").to_lowercase(),
                }));
            }
        };
        let a = joint.axis.xyz.0;
        let axis_vec = Vector3::new(a[0], a[1], a[2]);
        if !axis_vec.iter().all(|v| v.is_finite()) || axis_vec.norm() < 1e-12 {
            return Err(bad(format!("axis {a:?} is zero or not finite")));
        }
        // `1e308 1e308 0` is finite but its length overflows: normalised it would be zero.
        if !axis_vec.norm().is_finite() {
            return Err(bad(format!(
                "axis {a:?} is too long: its length overflows (give a unit vector)"
            )));
        }
        let axis = Unit::new_normalize(axis_vec);
        let limit = &joint.limit;
        let velocity = if limit.velocity > 0.0 {
            limit.velocity
        } else if kind == JointKind::Continuous && limit.velocity == 0.0 {
            f64::INFINITY
        } else {
            return Err(bad(format!(
                "velocity limit {} must be positive (a {} joint needs <limit velocity=\"..\">)",
                limit.velocity,
                kind.urdf_name()
            )));
        };
        if !velocity.is_finite() && kind != JointKind::Continuous {
            return Err(bad(format!(
                "velocity limit {} is not finite",
                limit.velocity
            )));
        }
        let limits = if kind == JointKind::Continuous {
            JointLimits {
                lower: f64::NEG_INFINITY,
                upper: f64::INFINITY,
                velocity,
            }
        } else {
            if !(limit.lower.is_finite() && limit.upper.is_finite() && limit.lower < limit.upper) {
                return Err(bad(format!(
                    "position limits lower {} upper {} are not a finite range with lower < upper",
                    limit.lower, limit.upper
                )));
            }
            JointLimits {
                lower: limit.lower,
                upper: limit.upper,
                velocity,
            }
        };
        Ok((origin, Some(Movable { kind, axis, limits })))
    }
}

/// The checked movable part of a joint.
struct Movable {
    kind: JointKind,
    axis: Unit<Vector3<f64>>,
    limits: JointLimits,
}

/// URDF `rpy`: fixed-axis roll about x, then pitch about y, then yaw about z,
/// `R = Rz(yaw) Ry(pitch) Rx(roll)`.
pub fn rpy_rotation(rpy: [f64; 3]) -> Rotation3<f64> {
    Rotation3::from_axis_angle(&Vector3::z_axis(), rpy[2])
        * Rotation3::from_axis_angle(&Vector3::y_axis(), rpy[1])
        * Rotation3::from_axis_angle(&Vector3::x_axis(), rpy[0])
}

impl Chain {
    /// Loads the chain from `root` down to `tip` of a URDF file.
    pub fn from_urdf_file(
        path: impl AsRef<Path>,
        root: &str,
        tip: &str,
    ) -> Result<Chain, RobotError> {
        UrdfTree::from_file(path)?.chain(root, tip)
    }

    /// Loads the chain from `root` down to `tip` of a URDF document held in memory.
    pub fn from_urdf_str(xml: &str, root: &str, tip: &str) -> Result<Chain, RobotError> {
        UrdfTree::from_urdf_str(xml)?.chain(root, tip)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A two-joint arm; `extra` is spliced in before `</robot>`.
    fn arm(extra: &str) -> String {
        format!(
            r#"<robot name="t">
  <link name="a"/><link name="b"/><link name="c"/>
  <joint name="j1" type="revolute"><parent link="a"/><child link="b"/>
    <axis xyz="0 0 1"/><limit lower="-1" upper="1" velocity="1"/></joint>
  <joint name="j2" type="prismatic"><parent link="b"/><child link="c"/>
    <origin xyz="0.1 0 0"/><axis xyz="1 0 0"/><limit lower="0" upper="0.2" velocity="1"/></joint>
  {extra}
</robot>"#
        )
    }

    fn problem(xml: &str, root: &str, tip: &str) -> UrdfProblem {
        match Chain::from_urdf_str(xml, root, tip) {
            Err(RobotError::Urdf { origin, problem }) => {
                assert_eq!(origin, "<string>");
                problem
            }
            other => panic!("expected a URDF error, got {other:?}"),
        }
    }

    #[test]
    fn loads_a_plain_chain() {
        let chain = Chain::from_urdf_str(&arm(""), "a", "c").unwrap();
        assert_eq!(chain.dof(), 2);
        assert_eq!(chain.joint_names(), ["j1", "j2"]);
        assert_eq!(chain.limits()[1].upper, 0.2);
    }

    #[test]
    fn malformed_xml_is_a_parse_error() {
        let xml = arm("").replace("</robot>", "");
        assert!(matches!(problem(&xml, "a", "c"), UrdfProblem::Parse(_)));
        assert!(matches!(
            problem("<robot><link name=", "a", "c"),
            UrdfProblem::Parse(_)
        ));
    }

    #[test]
    fn missing_links_are_named() {
        let xml =
            arm(r#"<joint name="j3" type="fixed"><parent link="c"/><child link="ghost"/></joint>"#);
        let p = problem(&xml, "a", "c");
        assert_eq!(
            p,
            UrdfProblem::MissingJointLink {
                joint: "j3".into(),
                role: "child",
                link: "ghost".into()
            }
        );
        let p = problem(&arm(""), "a", "nowhere");
        assert!(
            matches!(p, UrdfProblem::MissingLink { ref link, .. } if link == "nowhere"),
            "{p}"
        );
    }

    #[test]
    fn a_missing_joint_leaves_two_trees() {
        let xml = arm(r#"<link name="loose"/>"#);
        assert!(matches!(
            problem(&xml, "a", "c"),
            UrdfProblem::SeveralRoots { .. }
        ));
    }

    #[test]
    fn tip_not_below_root() {
        let p = problem(&arm(""), "c", "a");
        assert_eq!(
            p,
            UrdfProblem::TipNotBelowRoot {
                root: "c".into(),
                tip: "a".into()
            }
        );
        assert!(matches!(
            problem(&arm(""), "b", "b"),
            UrdfProblem::NoMovableJoint { .. }
        ));
    }

    #[test]
    fn closed_loops_are_rejected() {
        let two_parents =
            arm(r#"<joint name="j3" type="fixed"><parent link="a"/><child link="c"/></joint>"#);
        let p = problem(&two_parents, "a", "c");
        assert!(
            matches!(p, UrdfProblem::ClosedLoop { ref link, .. } if link == "c"),
            "{p}"
        );
        // b -> c -> b with a as a separate root: every link in the loop has one parent.
        let cycle = r#"<robot name="t"><link name="a"/><link name="b"/><link name="c"/>
            <joint name="x" type="fixed"><parent link="b"/><child link="c"/></joint>
            <joint name="y" type="fixed"><parent link="c"/><child link="b"/></joint></robot>"#;
        assert!(matches!(
            problem(cycle, "a", "c"),
            UrdfProblem::ClosedLoop { .. }
        ));
    }

    #[test]
    fn mimic_joint_on_the_chain_is_rejected_but_allowed_on_a_side_branch() {
        let xml = arm(
            r#"<link name="d"/><joint name="j3" type="revolute"><parent link="c"/><child link="d"/>
            <axis xyz="0 1 0"/><limit lower="-1" upper="1" velocity="1"/><mimic joint="j1"/></joint>"#,
        );
        assert_eq!(
            problem(&xml, "a", "d"),
            UrdfProblem::MimicJoint {
                joint: "j3".into(),
                leader: "j1".into()
            }
        );
        assert_eq!(Chain::from_urdf_str(&xml, "a", "c").unwrap().dof(), 2);
    }

    #[test]
    fn bad_joint_values_are_rejected() {
        let cases = [
            (r#"type="floating""#, "floating"),
            (r#"type="planar""#, "planar"),
        ];
        for (ty, name) in cases {
            let xml = arm("").replacen(r#"type="revolute""#, ty, 1);
            let p = problem(&xml, "a", "c");
            assert!(
                matches!(p, UrdfProblem::UnsupportedJoint { ref kind, .. } if kind == name),
                "{p}"
            );
        }
        for (from, to) in [
            (r#"<axis xyz="0 0 1"/>"#, r#"<axis xyz="0 0 0"/>"#),
            (r#"lower="-1" upper="1""#, r#"lower="1" upper="-1""#),
            (
                r#"lower="-1" upper="1" velocity="1""#,
                r#"lower="-1" upper="1" velocity="0""#,
            ),
            (r#"<origin xyz="0.1 0 0"/>"#, r#"<origin xyz="0.1 NaN 0"/>"#),
        ] {
            let xml = arm("").replacen(from, to, 1);
            let p = problem(&xml, "a", "c");
            assert!(matches!(p, UrdfProblem::BadJointValue { .. }), "{to}: {p}");
        }
    }

    #[test]
    fn an_axis_whose_length_overflows_is_refused() {
        for axis in ["1e308 1e308 0", "1.7e308 0 1.7e308", "-1e200 1e200 1e200"] {
            let xml = arm("").replacen(
                r#"<axis xyz="0 0 1"/>"#,
                &format!(r#"<axis xyz="{axis}"/>"#),
                1,
            );
            let p = problem(&xml, "a", "c");
            assert!(
                matches!(p, UrdfProblem::BadJointValue { ref what, .. } if what.contains("overflows")),
                "{axis}: {p}"
            );
        }
        // A long but representable axis is normalised.
        let xml = arm("").replacen(r#"<axis xyz="0 0 1"/>"#, r#"<axis xyz="0 0 1e150"/>"#, 1);
        assert!(Chain::from_urdf_str(&xml, "a", "c").is_ok());
    }

    #[test]
    fn content_after_the_robot_element_and_nul_bytes_are_refused() {
        let second = format!("{}\n<robot name=\"u\"><link name=\"x\"/></robot>", arm(""));
        let text = format!("{}\ntrailing words", arm(""));
        let nul = format!("{}\0\0<joint/>", arm(""));
        let nul_inside = arm("").replacen("<link name=\"c\"/>", "<link name=\"c\"/>\0", 1);
        for (xml, want) in [
            (&second, "an element <robot> at byte"),
            (&text, "text at byte"),
            (&nul, "a NUL byte at byte"),
            (&nul_inside, "a NUL byte at byte"),
        ] {
            let p = problem(xml, "a", "c");
            assert!(
                matches!(p, UrdfProblem::Parse(ref m) if m.contains(want)),
                "{want}: {p}"
            );
        }
        // Comments, processing instructions and white space after it are fine.
        let fine = format!("{}\n<!-- generated -->\n<?pi x?>\n\n", arm(""));
        assert!(Chain::from_urdf_str(&fine, "a", "c").is_ok());
    }

    #[test]
    fn rpy_is_fixed_axis_roll_pitch_yaw() {
        // R = Rz(y) Ry(p) Rx(r): the x axis of the rotated frame for pure yaw is (cos y, sin y, 0).
        let r = rpy_rotation([0.0, 0.0, 0.3]);
        assert!((r * Vector3::x() - Vector3::new(0.3f64.cos(), 0.3f64.sin(), 0.0)).norm() < 1e-15);
        // Roll first, then pitch: a point on y goes to z under roll 90, then to -x under pitch 90.
        let r = rpy_rotation([
            std::f64::consts::FRAC_PI_2,
            std::f64::consts::FRAC_PI_2,
            0.0,
        ]);
        assert!((r * Vector3::y() - Vector3::x()).norm() < 1e-15);
    }

    #[test]
    fn file_errors_name_the_file() {
        let err = UrdfTree::from_file("/nonexistent/robot.urdf").unwrap_err();
        assert!(
            err.to_string()
                .starts_with("/nonexistent/robot.urdf: cannot read"),
            "{err}"
        );
    }

    /// A serial chain of `n` revolute joints `j0..` between links `l0..ln`.
    fn long_chain(n: usize) -> String {
        let mut xml = String::from(r#"<robot name="c"><link name="l0"/>"#);
        for i in 0..n {
            xml += &format!(
                r#"<link name="l{}"/><joint name="j{i}" type="revolute"><parent link="l{i}"/><child link="l{}"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" velocity="1"/></joint>"#,
                i + 1,
                i + 1
            );
        }
        xml + "</robot>"
    }

    #[test]
    fn deep_nesting_is_refused_before_the_recursive_parser_sees_it() {
        // 30,000 nested elements overflowed the stack of the XML parser under urdf-rs.
        let n = 30_000;
        let xml = format!(
            r#"<robot name="x"><link name="a"/>{}{}</robot>"#,
            "<g>".repeat(n),
            "</g>".repeat(n)
        );
        let p = problem(&xml, "a", "a");
        assert_eq!(
            p,
            UrdfProblem::TooLarge {
                what: "XML nesting depth",
                count: MAX_URDF_DEPTH + 1,
                max: MAX_URDF_DEPTH
            }
        );
        assert!(p.to_string().contains("above the limit of 100"), "{p}");
    }

    #[test]
    fn joint_count_is_limited() {
        let xml = "<joint/>".repeat(MAX_URDF_JOINTS as usize + 1);
        let xml = format!("<robot name=\"x\"><link name=\"a\"/>{xml}</robot>");
        assert_eq!(
            problem(&xml, "a", "a"),
            UrdfProblem::TooLarge {
                what: "number of joints",
                count: MAX_URDF_JOINTS + 1,
                max: MAX_URDF_JOINTS
            }
        );
    }

    #[test]
    fn a_long_chain_loads_in_linear_time() {
        // The loop check walked from every link to the root: quadratic, 10 s for 20,000 joints
        // in a release build. Linear, it takes a fraction of a second.
        let xml = long_chain(20_000);
        let start = std::time::Instant::now();
        let tree = UrdfTree::from_urdf_str(&xml).unwrap();
        let chain = tree.chain("l0", "l20000").unwrap();
        let secs = start.elapsed().as_secs_f64();
        assert_eq!(chain.dof(), 20_000);
        assert!(secs < 4.0, "20,000 joints took {secs:.1} s");
        // An unknown link lists a few links, not all 20,001.
        let err = tree.chain("l0", "nowhere").unwrap_err().to_string();
        assert!(err.contains("and 19981 more") && err.len() < 400, "{err}");
    }

    #[test]
    fn oversized_files_are_refused_unread_and_name_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("big.urdf");
        let f = std::fs::File::create(&path).unwrap();
        f.set_len(MAX_URDF_BYTES + 10).unwrap();
        let err = UrdfTree::from_file(&path).unwrap_err();
        let text = err.to_string();
        assert!(
            text.starts_with(&path.display().to_string())
                && text.contains("file size in bytes")
                && text.contains("above the limit"),
            "{text}"
        );
    }
}
