//! Forward kinematics and the geometric Jacobian of a [`Chain`].
//!
//! Every pose is of a link frame in the chain's root frame; every Jacobian maps joint velocities
//! (rad/s, m/s) to the twist `[v; w]` of the tip, `v` being the velocity of the tip's origin.

use nalgebra::{DMatrix, Isometry3, Matrix3, Vector3};

use super::chain::{Chain, JointKind};
use super::error::RobotError;

/// Pose of every movable joint's frame (at its current value, before its own motion) and of
/// the tip, in the root frame.
struct Frames {
    /// Joint frames: origin on the joint axis, axis given in this frame.
    joints: Vec<Isometry3<f64>>,
    /// Tip link pose.
    tip: Isometry3<f64>,
}

impl Chain {
    fn frames(&self, q: &[f64]) -> Frames {
        let mut pose = Isometry3::identity();
        let mut joints = Vec::with_capacity(self.joints.len());
        for (joint, &value) in self.joints.iter().zip(q) {
            let frame = pose * joint.origin;
            joints.push(frame);
            pose = frame * joint.motion(value);
        }
        let tip_offset = self.links.last().map(|l| l.offset).unwrap_or_default();
        Frames {
            joints,
            tip: pose * tip_offset,
        }
    }

    /// Pose of the tip link in the root frame.
    ///
    /// ```
    /// let chain = ibvs::robot::Chain::from_urdf_file("robots/motoman_upj.urdf", "base_link", "flange")?;
    /// let flange = chain.fk(&[0.0; 6])?;
    /// assert!((flange.translation.vector - nalgebra::Vector3::new(0.5, 0.0, 0.62)).norm() < 1e-12);
    /// # Ok::<(), ibvs::robot::RobotError>(())
    /// ```
    pub fn fk(&self, q: &[f64]) -> Result<Isometry3<f64>, RobotError> {
        self.check_joints(q)?;
        Ok(self.frames(q).tip)
    }

    /// Pose of any link of the chain (root and tip included) in the root frame.
    pub fn fk_link(&self, q: &[f64], link: &str) -> Result<Isometry3<f64>, RobotError> {
        self.check_joints(q)?;
        let Some(entry) = self.links.iter().find(|l| l.name == link) else {
            let known: Vec<&str> = self.links.iter().map(|l| l.name.as_str()).collect();
            return Err(RobotError::LinkNotOnChain {
                chain: self.describe(),
                link: link.to_string(),
                known: known.join(", "),
            });
        };
        let mut pose = Isometry3::identity();
        for (joint, &value) in self.joints.iter().zip(q).take(entry.joints_above) {
            pose = pose * joint.origin * joint.motion(value);
        }
        Ok(pose * entry.offset)
    }

    /// Poses of all links of the chain in the root frame, in chain order ([`Chain::links`]).
    pub fn fk_links(&self, q: &[f64]) -> Result<Vec<Isometry3<f64>>, RobotError> {
        self.check_joints(q)?;
        let mut after_joint = Vec::with_capacity(self.joints.len() + 1);
        let mut pose = Isometry3::identity();
        after_joint.push(pose);
        for (joint, &value) in self.joints.iter().zip(q) {
            pose = pose * joint.origin * joint.motion(value);
            after_joint.push(pose);
        }
        Ok(self
            .links
            .iter()
            .map(|l| after_joint[l.joints_above] * l.offset)
            .collect())
    }

    /// Geometric Jacobian (6 x n) in the root frame: rows `[v; w]`, `v` the velocity of the tip
    /// origin. Column `i` is `[a x (p_tip - p_i); a]` for a rotational joint with world axis `a`
    /// through `p_i`, and `[a; 0]` for a prismatic one.
    pub fn jacobian(&self, q: &[f64]) -> Result<DMatrix<f64>, RobotError> {
        self.check_joints(q)?;
        let frames = self.frames(q);
        Ok(self.base_jacobian(&frames))
    }

    fn base_jacobian(&self, frames: &Frames) -> DMatrix<f64> {
        let p_tip = frames.tip.translation.vector;
        let mut jac = DMatrix::zeros(6, self.joints.len());
        for (i, (joint, frame)) in self.joints.iter().zip(&frames.joints).enumerate() {
            let axis = frame.rotation * joint.axis.into_inner();
            let (v, w) = match joint.kind {
                JointKind::Revolute | JointKind::Continuous => {
                    (axis.cross(&(p_tip - frame.translation.vector)), axis)
                }
                JointKind::Prismatic => (axis, Vector3::zeros()),
            };
            jac.fixed_view_mut::<3, 1>(0, i).copy_from(&v);
            jac.fixed_view_mut::<3, 1>(3, i).copy_from(&w);
        }
        jac
    }

    /// Geometric Jacobian in the tip frame: the tip twist `[v; w]` expressed in the tip frame
    /// (for a camera tip: the camera velocity screw of the interaction matrices).
    pub fn jacobian_tip(&self, q: &[f64]) -> Result<DMatrix<f64>, RobotError> {
        self.check_joints(q)?;
        let frames = self.frames(q);
        let base = self.base_jacobian(&frames);
        Ok(rotate_jacobian(
            &base,
            &frames
                .tip
                .rotation
                .to_rotation_matrix()
                .matrix()
                .transpose(),
        ))
    }

    /// Tip pose and both Jacobians in one pass.
    pub fn fk_with_jacobians(&self, q: &[f64]) -> Result<TipKinematics, RobotError> {
        self.check_joints(q)?;
        let frames = self.frames(q);
        let jacobian = self.base_jacobian(&frames);
        let jacobian_tip = rotate_jacobian(
            &jacobian,
            &frames
                .tip
                .rotation
                .to_rotation_matrix()
                .matrix()
                .transpose(),
        );
        Ok(TipKinematics {
            pose: frames.tip,
            jacobian,
            jacobian_tip,
        })
    }
}

/// Tip pose and Jacobians at one joint vector ([`Chain::fk_with_jacobians`]).
#[derive(Debug, Clone, PartialEq)]
pub struct TipKinematics {
    /// Tip pose in the root frame ([`Chain::fk`]).
    pub pose: Isometry3<f64>,
    /// Root-frame Jacobian ([`Chain::jacobian`]).
    pub jacobian: DMatrix<f64>,
    /// Tip-frame Jacobian ([`Chain::jacobian_tip`]).
    pub jacobian_tip: DMatrix<f64>,
}

/// `[R 0; 0 R] J`: re-expresses both halves of a twist Jacobian in another frame.
fn rotate_jacobian(jac: &DMatrix<f64>, r: &Matrix3<f64>) -> DMatrix<f64> {
    let mut out = jac.clone();
    out.rows_mut(0, 3).copy_from(&(r * jac.rows(0, 3)));
    out.rows_mut(3, 3).copy_from(&(r * jac.rows(3, 3)));
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix4, Rotation3};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    const UPJ: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/robots/motoman_upj.urdf");
    const TILTED: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/tilted_arm.urdf");

    /// Standard DH link transform `Rz(theta) Tz(d) Tx(a) Rx(alpha)`, written out by hand.
    fn dh(theta: f64, d: f64, a: f64, alpha: f64) -> Matrix4<f64> {
        let (st, ct) = theta.sin_cos();
        let (sa, ca) = alpha.sin_cos();
        Matrix4::new(
            ct,
            -st * ca,
            st * sa,
            a * ct, //
            st,
            ct * ca,
            -ct * sa,
            a * st, //
            0.0,
            sa,
            ca,
            d, //
            0.0,
            0.0,
            0.0,
            1.0,
        )
    }

    /// The DH table of docs/reference.md section 6 (theta offset deg, d, a, alpha deg).
    const DH_TABLE: [(f64, f64, f64, f64); 6] = [
        (0.0, 0.300, 0.150, -90.0),
        (-90.0, 0.0, 0.260, 0.0),
        (0.0, 0.0, 0.060, -90.0),
        (0.0, 0.260, 0.0, 90.0),
        (0.0, 0.0, 0.0, -90.0),
        (0.0, 0.090, 0.0, 0.0),
    ];

    fn dh_fk(q: &[f64]) -> Matrix4<f64> {
        DH_TABLE
            .iter()
            .zip(q)
            .fold(Matrix4::identity(), |t, (&(off, d, a, alpha), &qi)| {
                t * dh(off.to_radians() + qi, d, a, alpha.to_radians())
            })
    }

    fn random_q(chain: &Chain, rng: &mut ChaCha8Rng) -> Vec<f64> {
        chain
            .limits()
            .iter()
            .map(|l| {
                if l.lower.is_finite() {
                    rng.gen_range(l.lower..=l.upper)
                } else {
                    rng.gen_range(-4.0..4.0)
                }
            })
            .collect()
    }

    #[test]
    fn upj_flange_at_q0_is_reference_section_6() {
        let chain = Chain::from_urdf_file(UPJ, "base_link", "flange").unwrap();
        let p = chain.fk(&[0.0; 6]).unwrap().translation.vector;
        assert!((p - Vector3::new(0.500, 0.0, 0.620)).norm() < 1e-12, "{p}");
    }

    #[test]
    fn upj_fk_matches_reference_section_6_dh_table() {
        let chain = Chain::from_urdf_file(UPJ, "base_link", "tool0").unwrap();
        let camera = Chain::from_urdf_file(UPJ, "base_link", "camera_optical_frame").unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(6);
        for _ in 0..200 {
            let q = random_q(&chain, &mut rng);
            let expected = dh_fk(&q);
            // tool0 is DH frame 6, position and orientation.
            for pose in [chain.fk(&q).unwrap(), camera.fk(&q).unwrap()] {
                let got = pose.to_homogeneous();
                let dp = (got.fixed_view::<3, 1>(0, 3) - expected.fixed_view::<3, 1>(0, 3)).norm();
                let dr = (got.fixed_view::<3, 3>(0, 0) - expected.fixed_view::<3, 3>(0, 0)).norm();
                assert!(dp < 1e-9 && dr < 1e-9, "q = {q:?}: dp {dp:e}, dr {dr:e}");
            }
        }
    }

    /// Central differences of FK: `[dp/dq; log(R+ R-^T)/2h]` (base frame) and
    /// `[R^T dp/dq; log(R-^T R+)/2h]` (tip frame).
    fn finite_difference_jacobians(chain: &Chain, q: &[f64]) -> (DMatrix<f64>, DMatrix<f64>) {
        let h = 1e-6;
        let n = q.len();
        let r0 = chain.fk(q).unwrap().rotation;
        let mut base = DMatrix::zeros(6, n);
        let mut tip = DMatrix::zeros(6, n);
        for i in 0..n {
            let mut qp = q.to_vec();
            let mut qm = q.to_vec();
            qp[i] += h;
            qm[i] -= h;
            let (tp, tm) = (chain.fk(&qp).unwrap(), chain.fk(&qm).unwrap());
            let v = (tp.translation.vector - tm.translation.vector) / (2.0 * h);
            let w = (tp.rotation * tm.rotation.inverse()).scaled_axis() / (2.0 * h);
            let w_tip = (tm.rotation.inverse() * tp.rotation).scaled_axis() / (2.0 * h);
            base.fixed_view_mut::<3, 1>(0, i).copy_from(&v);
            base.fixed_view_mut::<3, 1>(3, i).copy_from(&w);
            tip.fixed_view_mut::<3, 1>(0, i)
                .copy_from(&(r0.inverse() * v));
            tip.fixed_view_mut::<3, 1>(3, i).copy_from(&w_tip);
        }
        (base, tip)
    }

    #[test]
    fn jacobians_match_finite_differences_of_fk() {
        let chains = [
            Chain::from_urdf_file(UPJ, "base_link", "camera_optical_frame").unwrap(),
            Chain::from_urdf_file(TILTED, "world", "tool_tip").unwrap(),
            Chain::from_urdf_file(TILTED, "carriage", "hand").unwrap(),
        ];
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for chain in &chains {
            for _ in 0..50 {
                let q = random_q(chain, &mut rng);
                let (fd_base, fd_tip) = finite_difference_jacobians(chain, &q);
                let kin = chain.fk_with_jacobians(&q).unwrap();
                let (base, tip) = (kin.jacobian, kin.jacobian_tip);
                assert!(
                    (&base - &fd_base).amax() < 1e-7,
                    "{}: {base} vs {fd_base}",
                    chain.describe()
                );
                assert!(
                    (&tip - &fd_tip).amax() < 1e-7,
                    "{}: {tip} vs {fd_tip}",
                    chain.describe()
                );
                assert_eq!(base, chain.jacobian(&q).unwrap());
                assert_eq!(tip, chain.jacobian_tip(&q).unwrap());
            }
        }
    }

    #[test]
    fn fk_link_agrees_with_chains_cut_at_that_link() {
        let full = Chain::from_urdf_file(TILTED, "world", "tool_tip").unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(8);
        let q = random_q(&full, &mut rng);
        let all = full.fk_links(&q).unwrap();
        for (link, pose) in full.links().iter().zip(&all) {
            let direct = full.fk_link(&q, &link.name).unwrap();
            assert!((direct.to_homogeneous() - pose.to_homogeneous()).amax() < 1e-12);
            if link.joints_above > 0 {
                let cut = Chain::from_urdf_file(TILTED, "world", &link.name).unwrap();
                let cut_pose = cut.fk(&q[..link.joints_above]).unwrap();
                assert!((cut_pose.to_homogeneous() - pose.to_homogeneous()).amax() < 1e-12);
            }
        }
        assert_eq!(full.links().len(), 10);
        assert!((all[0].to_homogeneous() - Matrix4::identity()).amax() == 0.0);
        let base = full.fk_link(&q, "base").unwrap();
        let expected = Rotation3::from_euler_angles(0.1, -0.2, 0.3);
        assert!((base.rotation.to_rotation_matrix().matrix() - expected.matrix()).amax() < 1e-15);
        assert!(matches!(
            full.fk_link(&q, "mast"),
            Err(RobotError::LinkNotOnChain { .. })
        ));
    }

    #[test]
    fn tilted_arm_chain_is_general() {
        let chain = Chain::from_urdf_file(TILTED, "world", "tool_tip").unwrap();
        let kinds: Vec<JointKind> = chain.joints().iter().map(|j| j.kind).collect();
        assert_eq!(
            kinds,
            [
                JointKind::Prismatic,
                JointKind::Revolute,
                JointKind::Continuous,
                JointKind::Prismatic,
                JointKind::Revolute,
                JointKind::Revolute
            ]
        );
        assert_eq!(
            chain.joint_names(),
            [
                "lift",
                "swing",
                "pitch",
                "telescope",
                "wrist_pitch",
                "wrist_roll"
            ]
        );
        // A prismatic joint moves the tip along its world axis without rotating it.
        let q = [0.1, 0.3, -0.4, 0.05, 0.2, -0.1];
        let mut q2 = q;
        q2[3] += 0.07;
        let (a, b) = (chain.fk(&q).unwrap(), chain.fk(&q2).unwrap());
        let axis_world = chain.fk_link(&q, "elbow_bracket").unwrap().rotation
            * (nalgebra::UnitQuaternion::from_euler_angles(0.05, 0.0, 0.0)
                * Vector3::new(1.0, 0.0, 0.2).normalize());
        let moved = b.translation.vector - a.translation.vector;
        assert!((moved - axis_world * 0.07).norm() < 1e-12);
        assert!(a.rotation.angle_to(&b.rotation) < 1e-12);
    }

    #[test]
    fn wrong_joint_count_and_nan_are_errors() {
        let chain = Chain::from_urdf_file(UPJ, "base_link", "tool0").unwrap();
        let err = chain.fk(&[0.0; 5]).unwrap_err();
        assert!(matches!(
            err,
            RobotError::JointCount {
                expected: 6,
                got: 5,
                ..
            }
        ));
        assert!(err.to_string().contains("motoman_upj.urdf"), "{err}");
        assert!(matches!(
            chain.jacobian(&[0.0, 0.0, f64::NAN, 0.0, 0.0, 0.0]),
            Err(RobotError::NonFiniteJoint { .. })
        ));
    }
}
