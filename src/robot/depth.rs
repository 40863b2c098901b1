//! The depth estimate of thesis eq. 3.54 (docs/reference.md section 4) from the camera pose.

use nalgebra::{Isometry3, Point3};

use super::error::DepthError;

/// Depth `Z = h |A_c| / z_c` (thesis eq. 3.54) of the point where the camera's optical axis meets
/// the table plane `z = 0` of the world frame.
///
/// `camera_in_world` is the pose of the camera optical frame (z forward) in the world (robot
/// base) frame, from forward kinematics. `h` is the camera height over the table,
/// `A = (x_w, y_w, 0)` the foot of the perpendicular from the camera to the table, and `A_c` its
/// coordinates in the camera frame. This is the object depth only for a thin object lying flat
/// under the optical axis.
///
/// Errors: a non-finite pose, a camera not above the table, an optical axis parallel to the
/// table or pointing away from it.
///
/// ```
/// use nalgebra::{Isometry3, Vector3};
/// // Camera 0.5 m above the table looking straight down (optical axis = world -z).
/// let down = Isometry3::new(Vector3::new(0.3, 0.1, 0.5), Vector3::new(std::f64::consts::PI, 0.0, 0.0));
/// let z = ibvs::robot::optical_axis_depth(&down)?;
/// assert!((z - 0.5).abs() < 1e-12);
/// # Ok::<(), ibvs::robot::DepthError>(())
/// ```
pub fn optical_axis_depth(camera_in_world: &Isometry3<f64>) -> Result<f64, DepthError> {
    if !camera_in_world
        .to_homogeneous()
        .iter()
        .all(|v| v.is_finite())
    {
        return Err(DepthError::NonFinite);
    }
    let camera = camera_in_world.translation.vector;
    let h = camera.z;
    if h <= 0.0 {
        return Err(DepthError::NotAboveTable { height: h });
    }
    let foot = Point3::new(camera.x, camera.y, 0.0);
    let foot_in_camera = camera_in_world.inverse_transform_point(&foot);
    let z_c = foot_in_camera.z;
    // z_c = h cos(beta) > 0 exactly when the optical axis points down towards the table.
    if z_c <= 0.0 {
        let axis_z = (camera_in_world.rotation * nalgebra::Vector3::z()).z;
        return Err(DepthError::AxisMissesTable { axis_z });
    }
    let depth = h * foot_in_camera.coords.norm() / z_c;
    if !depth.is_finite() {
        let axis_z = (camera_in_world.rotation * nalgebra::Vector3::z()).z;
        return Err(DepthError::AxisMissesTable { axis_z });
    }
    Ok(depth)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion, Vector3};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Distance along the optical axis to the plane `n . x = c`, by the general ray-plane formula.
    fn ray_to_plane(pose: &Isometry3<f64>, n: Vector3<f64>, c: f64) -> f64 {
        let origin = pose.translation.vector;
        let dir = pose.rotation * Vector3::z();
        (c - n.dot(&origin)) / n.dot(&dir)
    }

    #[test]
    fn eq_3_54_equals_the_distance_along_the_optical_axis_to_the_table() {
        let mut rng = ChaCha8Rng::seed_from_u64(354);
        let mut checked = 0;
        while checked < 500 {
            let pose = Isometry3::from_parts(
                Translation3::new(
                    rng.gen_range(-1.0..1.0),
                    rng.gen_range(-1.0..1.0),
                    rng.gen_range(0.05..1.5),
                ),
                UnitQuaternion::from_scaled_axis(Vector3::new(
                    rng.gen_range(-4.0..4.0),
                    rng.gen_range(-4.0..4.0),
                    rng.gen_range(-4.0..4.0),
                )),
            );
            let axis_z = (pose.rotation * Vector3::z()).z;
            match optical_axis_depth(&pose) {
                Ok(z) => {
                    let expected = ray_to_plane(&pose, Vector3::z(), 0.0);
                    assert!(
                        (z - expected).abs() <= 1e-12 * expected.max(1.0),
                        "{z} vs {expected}"
                    );
                    // The table point hit by the axis has camera-frame depth z on the axis.
                    let hit = pose.translation.vector + pose.rotation * Vector3::z() * z;
                    assert!(hit.z.abs() < 1e-9);
                    let in_camera = pose.inverse_transform_point(&hit.into());
                    assert!((in_camera.z - z).abs() < 1e-9 && in_camera.coords.xy().norm() < 1e-9);
                    checked += 1;
                }
                Err(DepthError::AxisMissesTable { .. }) => assert!(axis_z >= 0.0),
                Err(e) => panic!("{e}"),
            }
        }
    }

    #[test]
    fn undefined_depths_are_errors() {
        let level = Isometry3::translation(0.0, 0.0, 0.5);
        assert!(matches!(
            optical_axis_depth(&level),
            Err(DepthError::AxisMissesTable { .. })
        ));
        let sideways = Isometry3::new(
            Vector3::new(0.0, 0.0, 0.5),
            Vector3::new(std::f64::consts::FRAC_PI_2, 0.0, 0.0),
        );
        assert!(matches!(
            optical_axis_depth(&sideways),
            Err(DepthError::AxisMissesTable { .. })
        ));
        let below = Isometry3::new(
            Vector3::new(0.0, 0.0, -0.1),
            Vector3::new(std::f64::consts::PI, 0.0, 0.0),
        );
        assert!(matches!(
            optical_axis_depth(&below),
            Err(DepthError::NotAboveTable { .. })
        ));
        let nan = Isometry3::translation(f64::NAN, 0.0, 0.5);
        assert_eq!(optical_axis_depth(&nan), Err(DepthError::NonFinite));
    }
}
