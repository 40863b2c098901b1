//! Scenario files (TOML): the schema, the built-in scenarios and the range checks.
//!
//! Every table rejects unknown keys; every number is range-checked after parsing, and an error
//! names the file and the dotted key. Lengths are metres, angles degrees, image quantities pixels.

use super::SimError;
pub use super::target::Shape;
use crate::control::ControlConfig;
use crate::vision::Params;
use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use serde::{Deserialize, Serialize};
use std::io::Read;
use std::path::{Path, PathBuf};

/// The built-in scenarios, embedded in the binary: `(name, TOML text)`.
pub const BUILTIN: &[(&str, &str)] = &[
    ("task1", include_str!("../../scenarios/task1.toml")),
    ("task2", include_str!("../../scenarios/task2.toml")),
    ("task3", include_str!("../../scenarios/task3.toml")),
    ("task4", include_str!("../../scenarios/task4.toml")),
    (
        "robustness",
        include_str!("../../scenarios/robustness.toml"),
    ),
    ("dark", include_str!("../../scenarios/dark.toml")),
    ("speckles", include_str!("../../scenarios/speckles.toml")),
    ("uneven", include_str!("../../scenarios/uneven.toml")),
    ("occlusion", include_str!("../../scenarios/occlusion.toml")),
];

/// The built-in robot models a scenario can name as `urdf = "builtin:NAME"`.
pub const BUILTIN_ROBOTS: &[(&str, &str)] =
    &[("motoman_upj", include_str!("../../robots/motoman_upj.urdf"))];

/// A whole scenario.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Short name (used in outputs).
    pub name: String,
    /// One line saying what the scenario shows.
    #[serde(default)]
    pub description: String,
    /// The true camera.
    pub camera: CameraSpec,
    /// The controller's model of the camera (calibration errors).
    #[serde(default)]
    pub model: ModelSpec,
    /// The robot.
    pub robot: RobotSpec,
    /// The target object.
    pub target: TargetSpec,
    /// Background, illumination, noise and speckles.
    #[serde(default)]
    pub scene: SceneSpec,
    /// An optional occluder held between camera and target.
    #[serde(default)]
    pub occluder: Option<OccluderSpec>,
    /// The taught camera pose, in the target frame.
    pub taught: PoseSpec,
    /// The initial robot configuration.
    pub initial: InitialSpec,
    /// The control law and its constants.
    pub control: ControlConfig,
    /// The vision front end's parameters.
    #[serde(default)]
    pub vision: Params,
    /// Time step, iteration cap, seed.
    pub sim: SimSpec,
    /// Where it was read from (relative robot paths resolve against it).
    #[serde(skip)]
    source: Source,
}

/// The true camera: what the renderer uses.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraSpec {
    /// Image width (pixels).
    pub width: u32,
    /// Image height (pixels).
    pub height: u32,
    /// Focal length (pixels).
    pub focal: f64,
    /// Principal point `(u0, v0)` (pixels); default the image centre `((W-1)/2, (H-1)/2)`.
    #[serde(default, deserialize_with = "super::exact::option")]
    pub principal_point: Option<[f64; 2]>,
}

impl CameraSpec {
    /// The principal point, defaulting to the image centre (docs/reference.md 1).
    pub fn principal(&self) -> (f64, f64) {
        match self.principal_point {
            Some([u, v]) => (u, v),
            None => (
                (f64::from(self.width) - 1.0) / 2.0,
                (f64::from(self.height) - 1.0) / 2.0,
            ),
        }
    }
}

/// The controller's belief about the camera, as errors relative to the true one.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ModelSpec {
    /// Believed focal length = true focal length x this (1.05 is a +5 % error).
    pub focal_scale: f64,
    /// Believed principal point = true one + this (pixels).
    #[serde(deserialize_with = "super::exact::array")]
    pub principal_point_offset: [f64; 2],
}

impl Default for ModelSpec {
    fn default() -> Self {
        Self {
            focal_scale: 1.0,
            principal_point_offset: [0.0, 0.0],
        }
    }
}

/// The robot model.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSpec {
    /// A URDF file (relative to the scenario file) or `builtin:motoman_upj`.
    pub urdf: String,
    /// Root link of the chain (the world frame; the table is its `z = 0` plane).
    #[serde(default = "default_root")]
    pub root: String,
    /// Tip link: the camera's optical frame (z forward, x right, y down).
    #[serde(default = "default_tip")]
    pub tip: String,
    /// Start of the inverse kinematics (degrees / m); default the middle of the joint ranges.
    #[serde(default)]
    pub ik_seed_deg: Option<Vec<f64>>,
}

fn default_root() -> String {
    "base_link".into()
}

fn default_tip() -> String {
    "camera_optical_frame".into()
}

/// A rigid pose: position (m) and roll-pitch-yaw (degrees, `R = Rz(yaw) Ry(pitch) Rx(roll)`).
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PoseSpec {
    /// Position (m).
    #[serde(deserialize_with = "super::exact::array")]
    pub position: [f64; 3],
    /// Roll, pitch, yaw (degrees).
    #[serde(default, deserialize_with = "super::exact::array")]
    pub rpy_deg: [f64; 3],
}

impl PoseSpec {
    /// The pose as an isometry (child frame in parent frame).
    pub fn isometry(&self) -> Isometry3<f64> {
        let [r, p, y] = self.rpy_deg.map(f64::to_radians);
        Isometry3::from_parts(
            Translation3::new(self.position[0], self.position[1], self.position[2]),
            UnitQuaternion::from_euler_angles(r, p, y),
        )
    }
}

/// The target object: a flat shape of one gray level at a pose in the world.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TargetSpec {
    /// The shape.
    pub shape: Shape,
    /// The target frame in the world (on or above the table `z = 0`).
    pub pose: PoseSpec,
    /// Gray level of the object (0..255; darker than the background for the default polarity).
    pub gray: u8,
}

/// Background and disturbances of the image.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SceneSpec {
    /// Gray level of the table.
    pub background: u8,
    /// Illumination: a gain on the whole image.
    pub illumination: Illumination,
    /// Standard deviation of additive Gaussian noise (gray levels).
    pub noise_sigma: f64,
    /// Dark speckles scattered on every frame (dust, dirt).
    pub speckles: Option<SpeckleSpec>,
}

impl Default for SceneSpec {
    fn default() -> Self {
        Self {
            background: 200,
            illumination: Illumination::Uniform,
            noise_sigma: 0.0,
            speckles: None,
        }
    }
}

/// A gain field multiplying the image (thesis 2.4's lighting conditions).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum Illumination {
    /// Gain 1 everywhere.
    Uniform,
    /// A constant gain below 1.
    Dark {
        /// The gain (0 < level <= 1).
        level: f64,
    },
    /// A gain varying linearly across the image.
    Gradient {
        /// Gain at the image edge the direction points away from.
        from: f64,
        /// Gain at the opposite edge.
        to: f64,
        /// Direction of increase, degrees from +u towards +v.
        direction_deg: f64,
    },
    /// A Gaussian spot of light on a dimmer base.
    Spot {
        /// Gain far from the spot.
        base: f64,
        /// Gain at the spot's centre.
        peak: f64,
        /// Spot centre `(u, v)` in pixels.
        #[serde(deserialize_with = "super::exact::array")]
        center: [f64; 2],
        /// Standard deviation of the spot (pixels).
        radius: f64,
    },
}

/// Dark speckles: small discs at random places, new on every frame.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpeckleSpec {
    /// Number of speckles per frame.
    pub count: u32,
    /// Largest radius (pixels); each speckle's radius is uniform in `[0.5, max_radius]`.
    pub max_radius: f64,
    /// Gray level of the speckles.
    pub gray: u8,
}

/// A flat occluder, fixed in the world between camera and target.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OccluderSpec {
    /// Vertices in the world frame (m), at least 3, coplanar.
    #[serde(deserialize_with = "super::exact::arrays")]
    pub vertices: Vec<[f64; 3]>,
    /// Gray level.
    pub gray: u8,
}

/// The initial robot configuration: joint angles, or a camera pose reached by IK.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialSpec {
    /// Joint values (degrees for revolute joints, m for prismatic ones).
    #[serde(default)]
    pub joints_deg: Option<Vec<f64>>,
    /// A camera pose placed by inverse kinematics, in the frame `frame` names.
    #[serde(default)]
    pub camera: Option<PoseSpec>,
    /// The frame of `camera`: `"target"` (default) or `"world"`.
    #[serde(default)]
    pub frame: PoseFrame,
}

/// The frame a pose is given in.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum PoseFrame {
    /// The target frame.
    #[default]
    Target,
    /// The world (robot base) frame.
    World,
}

/// The simulation's clock, cap and seed.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimSpec {
    /// Time step (s).
    pub dt: f64,
    /// Iteration cap.
    pub max_iterations: u32,
    /// Seed of the image noise and speckles.
    #[serde(default)]
    pub seed: u64,
    /// Sub-rows per pixel row of the anti-aliased rasterizer.
    #[serde(default = "default_supersample")]
    pub supersample: u32,
}

fn default_supersample() -> u32 {
    8
}

/// The fixed-size arrays of a scenario: dotted key (`[]` for every element of a list) and the
/// number of elements.
const FIXED_ARRAYS: &[(&str, usize)] = &[
    ("camera.principal_point", 2),
    ("model.principal_point_offset", 2),
    ("target.pose.position", 3),
    ("target.pose.rpy_deg", 3),
    ("target.shape.vertices[]", 2),
    ("scene.illumination.center", 2),
    ("occluder.vertices[]", 3),
    ("taught.position", 3),
    ("taught.rpy_deg", 3),
    ("initial.camera.position", 3),
    ("initial.camera.rpy_deg", 3),
];

/// Refuses a fixed-size array with another number of elements, naming its key.
fn check_array_lengths(table: &toml::Table, file: &str) -> Result<(), SimError> {
    /// `value` at `key` (its segments so far), with `path` still to follow.
    fn walk(
        value: &toml::Value,
        key: &mut Vec<String>,
        path: &[&str],
        len: usize,
        file: &str,
    ) -> Result<(), SimError> {
        let Some((first, rest)) = path.split_first() else {
            return match value {
                toml::Value::Array(items) if items.len() != len => Err(SimError::Invalid {
                    file: file.to_string(),
                    key: key.join("."),
                    value: value.to_string(),
                    why: format!("must have exactly {len} numbers, not {}", items.len()),
                }),
                _ => Ok(()),
            };
        };
        let (name, each) = match first.strip_suffix("[]") {
            Some(name) => (name, true),
            None => (*first, false),
        };
        let Some(child) = value.get(name) else {
            return Ok(());
        };
        match (each, child) {
            (true, toml::Value::Array(items)) => {
                for (i, item) in items.iter().enumerate() {
                    key.push(format!("{name}[{i}]"));
                    walk(item, key, rest, len, file)?;
                    key.pop();
                }
                Ok(())
            }
            (true, _) => Ok(()),
            (false, _) => {
                key.push(name.to_string());
                walk(child, key, rest, len, file)?;
                key.pop();
                Ok(())
            }
        }
    }
    for (dotted, len) in FIXED_ARRAYS {
        let path: Vec<&str> = dotted.split('.').collect();
        let Some(top) = table.get(path[0]) else {
            continue;
        };
        walk(top, &mut vec![path[0].to_string()], &path[1..], *len, file)?;
    }
    Ok(())
}

/// Where a scenario came from, for error messages and relative paths.
#[derive(Debug, Clone, Default)]
pub struct Source {
    /// The file name, or `builtin:NAME`.
    pub label: String,
    /// The folder relative URDF paths are resolved against (none for built-ins).
    pub dir: Option<PathBuf>,
}

/// The longest scenario `name`, in bytes: it names outputs and is printed in every message.
pub const MAX_NAME_BYTES: usize = 200;

/// The longest scenario `description`, in bytes.
pub const MAX_DESCRIPTION_BYTES: usize = 4096;

/// The largest scenario file read, in bytes (1 MiB; the built-in ones take about 2 KB).
pub const MAX_SCENARIO_BYTES: u64 = 1 << 20;

impl Scenario {
    /// Parses and checks a scenario from TOML text; `label` names it in errors.
    pub fn from_toml_str(text: &str, label: &str) -> Result<Self, SimError> {
        // Fixed-size arrays first, so that a wrong count is named by its dotted key (the
        // schema below refuses it too, but names only the line).
        if let Ok(table) = text.parse::<toml::Table>() {
            check_array_lengths(&table, label)?;
        }
        let sc: Scenario = toml::from_str(text).map_err(|e| SimError::Parse {
            file: label.to_string(),
            message: e.to_string().trim_end().replace('\n', " | "),
        })?;
        let mut sc = sc;
        sc.source = Source {
            label: label.to_string(),
            dir: None,
        };
        sc.validate(label)?;
        Ok(sc)
    }

    /// Where the scenario came from: its file (relative robot paths resolve against the file's
    /// folder) or `builtin:NAME`.
    pub fn source(&self) -> &Source {
        &self.source
    }

    /// Reads and checks a scenario file.
    pub fn from_file(path: &Path) -> Result<Self, SimError> {
        let label = path.display().to_string();
        let read = |source| SimError::Read {
            file: label.clone(),
            source,
        };
        // At most one byte more than the limit is read: a huge file or an endless stream stops.
        let mut bytes = Vec::new();
        // Only a regular file: a FIFO without a writer would block the open.
        crate::files::open_regular(path)
            .and_then(|f| f.take(MAX_SCENARIO_BYTES + 1).read_to_end(&mut bytes))
            .map_err(read)?;
        if bytes.len() as u64 > MAX_SCENARIO_BYTES {
            return Err(read(std::io::Error::other(format!(
                "the file is larger than the limit of {MAX_SCENARIO_BYTES} bytes"
            ))));
        }
        let text = String::from_utf8(bytes).map_err(|e| {
            read(std::io::Error::new(
                std::io::ErrorKind::InvalidData,
                format!("not UTF-8 text (byte {})", e.utf8_error().valid_up_to()),
            ))
        })?;
        let mut sc = Self::from_toml_str(&text, &label)?;
        sc.source.dir = path.parent().map(Path::to_path_buf);
        Ok(sc)
    }

    /// A built-in scenario by name.
    pub fn builtin(name: &str) -> Option<Result<Self, SimError>> {
        let (_, text) = BUILTIN.iter().find(|(n, _)| *n == name)?;
        Some(Self::from_toml_str(text, &format!("builtin:{name}")))
    }

    /// A built-in scenario by name, or else a file path.
    pub fn load(name_or_file: &str) -> Result<Self, SimError> {
        if let Some(r) = Self::builtin(name_or_file) {
            return r;
        }
        let path = Path::new(name_or_file);
        // Anything there but a missing file is read and its own error told (a symbolic link
        // loop says so, instead of "no such scenario"); a dangling link is not found.
        match std::fs::metadata(path) {
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            _ => return Self::from_file(path),
        }
        Err(SimError::UnknownScenario(
            name_or_file.to_string(),
            BUILTIN
                .iter()
                .map(|(n, _)| *n)
                .collect::<Vec<_>>()
                .join(", "),
        ))
    }

    /// How errors name the scenario's robot description: its path, or `builtin:NAME`.
    pub fn urdf_origin(&self) -> String {
        let source = &self.source;
        if self.robot.urdf.starts_with("builtin:") {
            return self.robot.urdf.clone();
        }
        match &source.dir {
            Some(d) => d.join(&self.robot.urdf).display().to_string(),
            None => self.robot.urdf.clone(),
        }
    }

    /// The URDF text of the scenario's robot.
    pub fn urdf_text(&self) -> Result<String, SimError> {
        let source = &self.source;
        if let Some(name) = self.robot.urdf.strip_prefix("builtin:") {
            return BUILTIN_ROBOTS
                .iter()
                .find(|(n, _)| *n == name)
                .map(|(_, t)| t.to_string())
                .ok_or_else(|| SimError::Invalid {
                    file: source.label.clone(),
                    key: "robot.urdf".into(),
                    value: format!("{:?}", self.robot.urdf),
                    why: "no such built-in robot (built-in: motoman_upj)".into(),
                });
        }
        let path = match &source.dir {
            Some(d) => d.join(&self.robot.urdf),
            None => PathBuf::from(&self.robot.urdf),
        };
        crate::robot::read_urdf_text(&path).map_err(|e| SimError::Invalid {
            file: source.label.clone(),
            key: "robot.urdf".into(),
            value: format!("{:?}", self.robot.urdf),
            why: format!("{}: {e}", path.display()),
        })
    }

    /// Range checks that the schema alone cannot express.
    pub fn validate(&self, file: &str) -> Result<(), SimError> {
        let bad = |key: &str, value: String, why: &str| SimError::Invalid {
            file: file.to_string(),
            key: key.to_string(),
            value,
            why: why.to_string(),
        };
        let finite = |key: &str, x: f64| -> Result<(), SimError> {
            if x.is_finite() {
                Ok(())
            } else {
                Err(bad(key, x.to_string(), "must be a finite number"))
            }
        };
        let positive = |key: &str, x: f64| -> Result<(), SimError> {
            if x.is_finite() && x > 0.0 {
                Ok(())
            } else {
                Err(bad(key, x.to_string(), "must be a finite number > 0"))
            }
        };
        let pose = |key: &str, p: &PoseSpec| -> Result<(), SimError> {
            for (i, x) in p.position.iter().enumerate() {
                finite(&format!("{key}.position[{i}]"), *x)?;
            }
            for (i, x) in p.rpy_deg.iter().enumerate() {
                finite(&format!("{key}.rpy_deg[{i}]"), *x)?;
                if x.abs() > 360.0 {
                    return Err(bad(
                        &format!("{key}.rpy_deg[{i}]"),
                        x.to_string(),
                        "must be within [-360, 360] degrees",
                    ));
                }
            }
            Ok(())
        };

        // The name and description are printed and drawn into every output: bounded, so that a
        // 900 KB name is refused at once instead of rendered into every picture.
        for (key, text, max) in [
            ("name", &self.name, MAX_NAME_BYTES),
            ("description", &self.description, MAX_DESCRIPTION_BYTES),
        ] {
            if text.len() > max {
                let start: String = text.chars().take(40).collect();
                return Err(bad(
                    key,
                    format!("{start:?}... ({} bytes)", text.len()),
                    &format!("must be at most {max} bytes"),
                ));
            }
        }
        let c = &self.camera;
        if !(16..=8192).contains(&c.width) {
            return Err(bad(
                "camera.width",
                c.width.to_string(),
                "must be in 16..=8192",
            ));
        }
        if !(16..=8192).contains(&c.height) {
            return Err(bad(
                "camera.height",
                c.height.to_string(),
                "must be in 16..=8192",
            ));
        }
        positive("camera.focal", c.focal)?;
        // Below a pixel the whole half-space in front of the camera lands on a pixel or two.
        if !(1.0..=1e6).contains(&c.focal) {
            return Err(bad(
                "camera.focal",
                c.focal.to_string(),
                "must be in [1, 1e6] pixels",
            ));
        }
        if let Some([u, v]) = c.principal_point {
            if !(u.is_finite() && (0.0..f64::from(c.width)).contains(&u)) {
                return Err(bad(
                    "camera.principal_point[0]",
                    u.to_string(),
                    "must lie inside the image",
                ));
            }
            if !(v.is_finite() && (0.0..f64::from(c.height)).contains(&v)) {
                return Err(bad(
                    "camera.principal_point[1]",
                    v.to_string(),
                    "must lie inside the image",
                ));
            }
        }
        let m = &self.model;
        if !(m.focal_scale.is_finite() && (0.5..=2.0).contains(&m.focal_scale)) {
            return Err(bad(
                "model.focal_scale",
                m.focal_scale.to_string(),
                "must be in [0.5, 2.0]",
            ));
        }
        for (i, x) in m.principal_point_offset.iter().enumerate() {
            if !(x.is_finite() && x.abs() <= 100.0) {
                return Err(bad(
                    &format!("model.principal_point_offset[{i}]"),
                    x.to_string(),
                    "must be within +-100 pixels",
                ));
            }
        }

        match &self.target.shape {
            Shape::Rectangle { width, height } => {
                positive("target.shape.width", *width)?;
                positive("target.shape.height", *height)?;
            }
            Shape::Star {
                points,
                outer_radius,
                inner_radius,
                aspect,
            } => {
                if !(3..=64).contains(points) {
                    return Err(bad(
                        "target.shape.points",
                        points.to_string(),
                        "must be in 3..=64",
                    ));
                }
                positive("target.shape.outer_radius", *outer_radius)?;
                positive("target.shape.inner_radius", *inner_radius)?;
                if inner_radius >= outer_radius {
                    return Err(bad(
                        "target.shape.inner_radius",
                        inner_radius.to_string(),
                        "must be smaller than outer_radius",
                    ));
                }
                if !(aspect.is_finite() && (0.2..=5.0).contains(aspect)) {
                    return Err(bad(
                        "target.shape.aspect",
                        aspect.to_string(),
                        "must be in [0.2, 5]",
                    ));
                }
            }
            Shape::DateCore { length, width } => {
                positive("target.shape.length", *length)?;
                positive("target.shape.width", *width)?;
                if width >= length {
                    return Err(bad(
                        "target.shape.width",
                        width.to_string(),
                        "must be smaller than length (the arcs must meet at sharp tips)",
                    ));
                }
            }
            Shape::Polygon { vertices } => {
                if vertices.len() < 3 {
                    return Err(bad(
                        "target.shape.vertices",
                        format!("{} vertices", vertices.len()),
                        "a polygon needs at least 3 vertices",
                    ));
                }
                for (i, v) in vertices.iter().enumerate() {
                    finite(&format!("target.shape.vertices[{i}][0]"), v[0])?;
                    finite(&format!("target.shape.vertices[{i}][1]"), v[1])?;
                }
                if super::target::signed_area(&super::target::outline(&self.target.shape)).abs()
                    < 1e-12
                {
                    return Err(bad(
                        "target.shape.vertices",
                        format!("{vertices:?}"),
                        "the polygon has zero area",
                    ));
                }
            }
        }
        pose("target.pose", &self.target.pose)?;
        if self.target.pose.position[2] < 0.0 {
            return Err(bad(
                "target.pose.position[2]",
                self.target.pose.position[2].to_string(),
                "the target must lie on or above the table (z >= 0)",
            ));
        }

        let s = &self.scene;
        match &s.illumination {
            Illumination::Uniform => {}
            Illumination::Dark { level } => {
                if !(level.is_finite() && *level > 0.0 && *level <= 1.0) {
                    return Err(bad(
                        "scene.illumination.level",
                        level.to_string(),
                        "must be in (0, 1]",
                    ));
                }
            }
            Illumination::Gradient {
                from,
                to,
                direction_deg,
            } => {
                for (k, x) in [("from", from), ("to", to)] {
                    if !(x.is_finite() && *x > 0.0 && *x <= 2.0) {
                        return Err(bad(
                            &format!("scene.illumination.{k}"),
                            x.to_string(),
                            "must be in (0, 2]",
                        ));
                    }
                }
                finite("scene.illumination.direction_deg", *direction_deg)?;
            }
            Illumination::Spot {
                base,
                peak,
                center,
                radius,
            } => {
                for (k, x) in [("base", base), ("peak", peak)] {
                    if !(x.is_finite() && *x > 0.0 && *x <= 2.0) {
                        return Err(bad(
                            &format!("scene.illumination.{k}"),
                            x.to_string(),
                            "must be in (0, 2]",
                        ));
                    }
                }
                finite("scene.illumination.center[0]", center[0])?;
                finite("scene.illumination.center[1]", center[1])?;
                positive("scene.illumination.radius", *radius)?;
            }
        }
        if !(s.noise_sigma.is_finite() && (0.0..=64.0).contains(&s.noise_sigma)) {
            return Err(bad(
                "scene.noise_sigma",
                s.noise_sigma.to_string(),
                "must be in [0, 64]",
            ));
        }
        if let Some(sp) = &s.speckles {
            if sp.count > 100_000 {
                return Err(bad(
                    "scene.speckles.count",
                    sp.count.to_string(),
                    "must be at most 100000",
                ));
            }
            if !(sp.max_radius.is_finite() && (0.5..=20.0).contains(&sp.max_radius)) {
                return Err(bad(
                    "scene.speckles.max_radius",
                    sp.max_radius.to_string(),
                    "must be in [0.5, 20] pixels",
                ));
            }
        }
        if let Some(o) = &self.occluder {
            if o.vertices.len() < 3 {
                return Err(bad(
                    "occluder.vertices",
                    format!("{} vertices", o.vertices.len()),
                    "an occluder needs at least 3 vertices",
                ));
            }
            for (i, v) in o.vertices.iter().enumerate() {
                for k in 0..3 {
                    finite(&format!("occluder.vertices[{i}][{k}]"), v[k])?;
                }
            }
        }
        pose("taught", &self.taught)?;
        match (&self.initial.joints_deg, &self.initial.camera) {
            (Some(q), None) => {
                for (i, x) in q.iter().enumerate() {
                    finite(&format!("initial.joints_deg[{i}]"), *x)?;
                }
            }
            (None, Some(p)) => pose("initial.camera", p)?,
            _ => {
                return Err(bad(
                    "initial",
                    "{..}".into(),
                    "give exactly one of `joints_deg` and `camera`",
                ));
            }
        }
        if self.vision.radius > 64 {
            return Err(bad(
                "vision.radius",
                self.vision.radius.to_string(),
                "must be at most 64",
            ));
        }
        if self.vision.speckle_radius > 16 {
            return Err(bad(
                "vision.speckle_radius",
                self.vision.speckle_radius.to_string(),
                "must be at most 16",
            ));
        }
        let sim = &self.sim;
        if !(sim.dt.is_finite() && sim.dt > 0.0 && sim.dt <= 1.0) {
            return Err(bad("sim.dt", sim.dt.to_string(), "must be in (0, 1] s"));
        }
        if !(1..=1_000_000).contains(&sim.max_iterations) {
            return Err(bad(
                "sim.max_iterations",
                sim.max_iterations.to_string(),
                "must be in 1..=1000000",
            ));
        }
        if !(1..=64).contains(&sim.supersample) {
            return Err(bad(
                "sim.supersample",
                sim.supersample.to_string(),
                "must be in 1..=64",
            ));
        }
        self.control.validate().map_err(|e| match e {
            crate::control::ControlError::Config { key, value, reason } => SimError::Invalid {
                file: file.to_string(),
                key: format!("control.{key}"),
                value: value.to_string(),
                why: reason.to_string(),
            },
            other => SimError::Parse {
                file: file.to_string(),
                message: format!("control: {other}"),
            },
        })?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn task1() -> &'static str {
        BUILTIN.iter().find(|(n, _)| *n == "task1").unwrap().1
    }

    /// The error of task1 with `from` replaced by `to`.
    fn refusal(from: &str, to: &str) -> String {
        let text = task1();
        assert!(text.contains(from), "task1 has no {from:?}");
        match Scenario::from_toml_str(&text.replacen(from, to, 1), "t.toml") {
            Ok(_) => panic!("{to:?} was accepted"),
            Err(e) => e.to_string(),
        }
    }

    #[test]
    fn arrays_with_another_count_are_refused_by_their_key() {
        // Before: four or ten elements passed as the first three.
        let cases = [
            (
                "position = [0.0, 0.0, 0.3483]",
                "position = [0.0, 0.0, 0.3483, 1]",
                "key `taught.position` = [0.0, 0.0, 0.3483, 1]: must have exactly 3 numbers, not 4",
            ),
            (
                "position = [0.0, 0.0, 0.3483]",
                "position = [0, 0, 0.3483, 1, 2, 3, 4, 5, 6, 7]",
                "key `taught.position`",
            ),
            (
                "position = [0.0, 0.0, 0.3483]",
                "position = [0.0, 0.0]",
                "must have exactly 3 numbers, not 2",
            ),
            (
                "rpy_deg = [180.0, 0.0, 44.0]",
                "rpy_deg = [180.0, 0.0, 44.0, 0.0]",
                "key `taught.rpy_deg`",
            ),
            (
                "rpy_deg = [0.0, -30.0, 0.0]",
                "rpy_deg = [0.0, -30.0, 0.0, 9]",
                "key `target.pose.rpy_deg`",
            ),
            (
                "rpy_deg = [180.0, 0.0, 0.94]",
                "rpy_deg = [180.0, 0.0, 0.94, 1]",
                "key `initial.camera.rpy_deg`",
            ),
            (
                "focal = 1081.0",
                "focal = 1081.0\nprincipal_point = [319.5, 239.5, 1]",
                "key `camera.principal_point` = [319.5, 239.5, 1]: must have exactly 2 numbers, not 3",
            ),
        ];
        for (from, to, want) in cases {
            let e = refusal(from, to);
            assert!(e.contains(want), "{to}: {e}");
            assert!(e.starts_with("scenario t.toml: "), "{e}");
        }
        // Trailing junk of another type inside the array: refused too.
        let e = refusal(
            "position = [0.0, 0.0, 0.3483]",
            "position = [0.0, 0.0, 0.3483, \"x\"]",
        );
        assert!(e.contains("taught.position"), "{e}");
        // The schema refuses a wrong count even without the key check (the library's own
        // deserialiser).
        let v: Result<PoseSpec, _> = toml::from_str("position = [1.0, 2.0, 3.0, 4.0]");
        assert!(v.unwrap_err().to_string().contains("exactly 3 numbers"));
        let v: Result<OccluderSpec, _> =
            toml::from_str("gray = 1\nvertices = [[0.0, 0.0, 0.0], [1.0, 1.0]]");
        assert!(v.unwrap_err().to_string().contains("exactly 3 numbers"));
    }

    #[test]
    fn a_huge_name_is_refused_at_once_and_shown_short() {
        let name = "n".repeat(900_000);
        let t0 = std::time::Instant::now();
        let e = refusal("name = \"task1\"", &format!("name = \"{name}\""));
        assert!(t0.elapsed().as_secs() < 5);
        assert!(e.contains("key `name`"), "{e}");
        assert!(
            e.contains("(900000 bytes): must be at most 200 bytes"),
            "{e}"
        );
        assert!(e.len() < 300, "{} bytes", e.len());
    }

    #[test]
    fn a_focal_length_below_a_pixel_is_refused_by_its_key() {
        // Before: "teaching failed at the taught pose: ... a single gray level", naming nothing.
        let e = refusal("focal = 1081.0", "focal = 1e-9");
        assert!(
            e.contains("key `camera.focal` = 0.000000001: must be in [1, 1e6] pixels"),
            "{e}"
        );
    }

    #[cfg(unix)]
    #[test]
    fn a_symlink_loop_and_a_fifo_are_named_for_what_they_are() {
        let dir = tempfile::tempdir().unwrap();
        let looped = dir.path().join("loop.toml");
        std::os::unix::fs::symlink(&looped, &looped).unwrap();
        let e = crate::error_chain(&Scenario::load(looped.to_str().unwrap()).unwrap_err());
        assert!(
            e.contains("loop.toml") && e.contains("symbolic links"),
            "{e}"
        );
        let fifo = dir.path().join("fifo.toml");
        rustix::fs::mkfifoat(rustix::fs::CWD, &fifo, rustix::fs::Mode::RUSR).unwrap();
        let e = crate::error_chain(&Scenario::load(fifo.to_str().unwrap()).unwrap_err());
        assert!(e.contains("is a FIFO (named pipe)"), "{e}");
    }
}
