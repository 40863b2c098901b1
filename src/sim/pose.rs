//! How far the camera ended from its goal: the pose error against the taught pose, or against
//! the nearest pose that sees the same image when the target has rotational symmetry.

use nalgebra::Isometry3;
use serde::Serialize;

/// Camera pose error against the taught pose, or against the nearest pose that sees the same
/// image because the target has rotational symmetry (every turn of the symmetry about the
/// target's normal).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PoseError {
    /// Distance between the camera origins (m).
    pub translation_m: f64,
    /// Angle of the relative rotation (degrees).
    pub rotation_deg: f64,
}

/// The taught camera pose turned about the target's normal (through the target frame's origin)
/// by every step of the target's rotational symmetry of order `n`: every pose that sees the
/// taught image. The first is the taught pose itself.
pub fn equivalent_taught_poses(
    taught: &Isometry3<f64>,
    target: &Isometry3<f64>,
    n: u32,
) -> Vec<Isometry3<f64>> {
    let mut poses = vec![*taught];
    poses.extend((1..n).map(|k| {
        let turn = Isometry3::rotation(
            nalgebra::Vector3::z() * (2.0 * std::f64::consts::PI * f64::from(k) / f64::from(n)),
        );
        target * turn * target.inverse() * taught
    }));
    poses
}

/// The pose error of `cam` against the nearest (smallest rotation) of `taught`.
pub fn pose_error_nearest(cam: &Isometry3<f64>, taught: &[Isometry3<f64>]) -> PoseError {
    taught
        .iter()
        .map(|t| pose_error(cam, t))
        .min_by(|a, b| a.rotation_deg.total_cmp(&b.rotation_deg))
        .unwrap_or(PoseError {
            translation_m: f64::NAN,
            rotation_deg: f64::NAN,
        })
}

/// The pose error of `cam` against `taught`.
pub fn pose_error(cam: &Isometry3<f64>, taught: &Isometry3<f64>) -> PoseError {
    let d = taught.inverse() * cam;
    PoseError {
        translation_m: (cam.translation.vector - taught.translation.vector).norm(),
        rotation_deg: d.rotation.angle().to_degrees(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_half_turn_about_a_symmetric_targets_normal_is_no_error() {
        // Target tilted and moved; the taught camera 0.3 m along its normal.
        let target = Isometry3::new(
            nalgebra::Vector3::new(0.5, 0.1, 0.03),
            nalgebra::Vector3::new(0.0, -0.5, 0.2),
        );
        let taught = target
            * Isometry3::new(
                nalgebra::Vector3::new(0.0, 0.0, 0.3),
                nalgebra::Vector3::new(std::f64::consts::PI, 0.0, 0.0),
            );
        let half_turn = target
            * Isometry3::rotation(nalgebra::Vector3::z() * std::f64::consts::PI)
            * target.inverse()
            * taught;
        let raw = pose_error(&half_turn, &taught);
        assert!((raw.rotation_deg - 180.0).abs() < 1e-9, "{raw:?}");
        let one = equivalent_taught_poses(&taught, &target, 1);
        assert_eq!(pose_error_nearest(&half_turn, &one), raw);
        let two = equivalent_taught_poses(&taught, &target, 2);
        let e = pose_error_nearest(&half_turn, &two);
        assert!(e.translation_m < 1e-12 && e.rotation_deg < 1e-6, "{e:?}");
        // A quarter turn is not equivalent for a two-fold target: 90 deg either way.
        let quarter = target
            * Isometry3::rotation(nalgebra::Vector3::z() * std::f64::consts::FRAC_PI_2)
            * target.inverse()
            * taught;
        assert!((pose_error_nearest(&quarter, &two).rotation_deg - 90.0).abs() < 1e-9);
    }

    #[test]
    fn pose_error_measures_distance_and_angle() {
        let a = Isometry3::identity();
        let b = Isometry3::new(
            nalgebra::Vector3::new(0.003, 0.004, 0.0),
            nalgebra::Vector3::new(0.0, 0.0, 2f64.to_radians()),
        );
        let e = pose_error(&b, &a);
        assert!((e.translation_m - 0.005).abs() < 1e-12);
        assert!((e.rotation_deg - 2.0).abs() < 1e-9);
    }
}
