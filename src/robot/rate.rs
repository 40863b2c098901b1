//! Resolved-rate control: a camera (tip) twist in the tip frame -> joint velocities, by damped
//! least squares with adaptive damping, joint velocity and position limits enforced.
//!
//! `qdot = sum_i sigma_i / (sigma_i^2 + lambda^2) v_i u_i^T V` over the SVD `J = U S V^T` of the
//! tip-frame Jacobian (damped least squares, Nakamura & Hanafusa 1986). The damping is zero away
//! from singularities and grows smoothly inside the singular region `sigma_min < epsilon`:
//! `lambda^2 = (1 - (sigma_min / epsilon)^2) lambda_max^2` (Maciejewski & Klein 1988).

use nalgebra::{DMatrix, DVector, Vector6};

use super::chain::Chain;
use super::error::RobotError;

/// Tuning of [`resolved_rate`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RateOptions {
    /// `epsilon`: damping starts when the smallest singular value of the Jacobian falls below it.
    pub singular_region: f64,
    /// `lambda_max`: the damping factor at an exact singularity.
    pub max_damping: f64,
    /// Keep each joint inside its position limits over the step `dt`.
    pub enforce_position_limits: bool,
    /// Scale the joint velocities down uniformly so no joint exceeds its velocity limit.
    pub enforce_velocity_limits: bool,
}

impl Default for RateOptions {
    fn default() -> Self {
        Self {
            singular_region: 0.05,
            max_damping: 0.05,
            enforce_position_limits: true,
            enforce_velocity_limits: true,
        }
    }
}

/// Which limit a joint reached.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LimitKind {
    /// The joint would have passed its lower position limit within `dt`; it stops there.
    Lower,
    /// The joint would have passed its upper position limit within `dt`; it stops there.
    Upper,
    /// The joint's speed exceeded its velocity limit; all joints were scaled down together.
    Velocity,
}

/// A limit reached during one resolved-rate step.
#[derive(Debug, Clone, PartialEq)]
pub struct LimitHit {
    /// Index of the joint in the chain.
    pub index: usize,
    /// Joint name.
    pub joint: String,
    /// Which limit.
    pub kind: LimitKind,
}

/// Result of one resolved-rate step.
#[derive(Debug, Clone, PartialEq)]
pub struct RateOutput {
    /// Joint velocities (rad/s, m/s), in chain order, within the limits.
    pub qdot: DVector<f64>,
    /// Damping factor `lambda` used (0 away from singularities).
    pub damping: f64,
    /// Smallest singular value of the tip-frame Jacobian at `q`.
    pub min_singular_value: f64,
    /// Uniform factor (<= 1) applied for the velocity limits.
    pub velocity_scale: f64,
    /// Tip twist the joint velocities actually produce, `J_tip qdot`, in the tip frame.
    pub achieved_twist: Vector6<f64>,
    /// The limits reached (empty when the twist was followed freely).
    pub limits_hit: Vec<LimitHit>,
}

impl RateOptions {
    pub(crate) fn check(&self) -> Result<(), RobotError> {
        for (name, value) in [
            ("singular_region", self.singular_region),
            ("max_damping", self.max_damping),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(RobotError::InvalidOption {
                    name,
                    value,
                    reason: "must be finite and >= 0",
                });
            }
        }
        Ok(())
    }

    /// `lambda` for a smallest singular value `sigma_min`.
    pub fn damping(&self, sigma_min: f64) -> f64 {
        if sigma_min >= self.singular_region {
            0.0
        } else {
            let ratio = sigma_min / self.singular_region;
            self.max_damping * (1.0 - ratio * ratio).sqrt()
        }
    }
}

/// Joint velocities that move the tip with `twist` (`[v; w]` of the tip, in the tip frame:
/// the camera velocity screw when the tip is the camera frame) over a control period `dt` (s).
///
/// `q` must be inside the position limits. Joints that would pass a position limit within `dt`
/// are stopped exactly at it and the others re-solved for the rest of the twist; then all
/// velocities are scaled down together if one exceeds its velocity limit. Every limit reached is
/// listed in [`RateOutput::limits_hit`].
pub fn resolved_rate(
    chain: &Chain,
    q: &[f64],
    twist: &Vector6<f64>,
    dt: f64,
    options: &RateOptions,
) -> Result<RateOutput, RobotError> {
    options.check()?;
    chain.check_within_limits(q, 1e-9)?;
    if !twist.iter().all(|v| v.is_finite()) {
        return Err(RobotError::NonFinite {
            what: format!("tip twist {:?}", twist.as_slice()),
        });
    }
    if !(dt.is_finite() && dt > 0.0) {
        return Err(RobotError::InvalidOption {
            name: "dt",
            value: dt,
            reason: "the control period must be finite and > 0",
        });
    }
    let n = chain.dof();
    let jac = chain.jacobian_tip(q)?;
    let sigma_min = smallest_singular_value(&jac);
    let damping = options.damping(sigma_min);

    let mut qdot = DVector::zeros(n);
    let mut pinned = vec![false; n];
    let mut hits = Vec::new();
    // Each pass pins at least one more joint at a position limit, so n + 1 passes suffice.
    for _ in 0..=n {
        let free: Vec<usize> = (0..n).filter(|&i| !pinned[i]).collect();
        let mut rest = *twist;
        for i in (0..n).filter(|&i| pinned[i]) {
            rest -= jac.fixed_view::<6, 1>(0, i) * qdot[i];
        }
        let sub = jac.select_columns(free.iter());
        let solved = damped_least_squares(&sub, &rest, damping);
        for (k, &i) in free.iter().enumerate() {
            qdot[i] = solved[k];
        }
        if !options.enforce_position_limits {
            break;
        }
        let mut newly_pinned = false;
        for &i in &free {
            let limits = chain.joints()[i].limits;
            let next = q[i] + qdot[i] * dt;
            let stop = if next > limits.upper {
                Some((limits.upper, LimitKind::Upper))
            } else if next < limits.lower {
                Some((limits.lower, LimitKind::Lower))
            } else {
                None
            };
            if let Some((bound, kind)) = stop {
                // q may sit up to the tolerance beyond the bound: never move further out.
                qdot[i] = match kind {
                    LimitKind::Upper => ((bound - q[i]) / dt).max(0.0).min(qdot[i]),
                    _ => ((bound - q[i]) / dt).min(0.0).max(qdot[i]),
                };
                pinned[i] = true;
                newly_pinned = true;
                hits.push(LimitHit {
                    index: i,
                    joint: chain.joints()[i].name.clone(),
                    kind,
                });
            }
        }
        if !newly_pinned {
            break;
        }
    }

    let mut velocity_scale: f64 = 1.0;
    if options.enforce_velocity_limits {
        for (i, joint) in chain.joints().iter().enumerate() {
            let speed = qdot[i].abs();
            if speed > joint.limits.velocity {
                velocity_scale = velocity_scale.min(joint.limits.velocity / speed);
                hits.push(LimitHit {
                    index: i,
                    joint: joint.name.clone(),
                    kind: LimitKind::Velocity,
                });
            }
        }
        // Scaling every joint together keeps the direction of the motion.
        qdot *= velocity_scale;
    }
    let achieved = &jac * &qdot;
    let achieved_twist = Vector6::from_iterator(achieved.iter().copied());
    if !qdot.iter().all(|v| v.is_finite()) {
        return Err(RobotError::NonFinite {
            what: format!("joint velocities for tip twist {:?}", twist.as_slice()),
        });
    }
    Ok(RateOutput {
        qdot,
        damping,
        min_singular_value: sigma_min,
        velocity_scale,
        achieved_twist,
        limits_hit: hits,
    })
}

/// Smallest of the `min(6, n)` singular values of a 6 x n Jacobian.
pub fn smallest_singular_value(jac: &DMatrix<f64>) -> f64 {
    if jac.ncols() == 0 {
        return 0.0;
    }
    jac.singular_values().min()
}

/// `x = J^T (J J^T + lambda^2 I)^-1 b`, through the SVD so it holds for any shape of `J`.
/// With `lambda = 0` this is the pseudo-inverse solution (singular values below 1e-12 dropped).
pub fn damped_least_squares(jac: &DMatrix<f64>, b: &Vector6<f64>, damping: f64) -> DVector<f64> {
    let n = jac.ncols();
    if n == 0 {
        return DVector::zeros(0);
    }
    let svd = jac.clone().svd(true, true);
    let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else {
        return DVector::zeros(n);
    };
    let b = DVector::from_column_slice(b.as_slice());
    let lambda2 = damping * damping;
    let mut x = DVector::zeros(n);
    for (k, &sigma) in svd.singular_values.iter().enumerate() {
        let denom = sigma * sigma + lambda2;
        if denom <= 1e-24 || (lambda2 == 0.0 && sigma < 1e-12) {
            continue;
        }
        let coeff = sigma / denom * u.column(k).dot(&b);
        x += v_t.row(k).transpose() * coeff;
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::LimitKind;

    const UPJ: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/robots/motoman_upj.urdf");

    fn camera_chain() -> Chain {
        Chain::from_urdf_file(UPJ, "base_link", "camera_optical_frame").unwrap()
    }

    /// A pose with the camera looking down at the table, far from singularities.
    const LOOK_DOWN: [f64; 6] = [0.2, 0.4, 0.3, 0.1, -1.2, 0.3];

    #[test]
    fn follows_the_twist_exactly_away_from_singularities() {
        let chain = camera_chain();
        let twist = Vector6::new(0.01, -0.02, 0.015, 0.05, -0.03, 0.08);
        let out = resolved_rate(&chain, &LOOK_DOWN, &twist, 0.01, &RateOptions::default()).unwrap();
        assert_eq!(out.damping, 0.0);
        assert!(out.min_singular_value > 0.05);
        assert!(out.limits_hit.is_empty());
        assert!((out.achieved_twist - twist).norm() < 1e-12);
        // Integrating qdot moves the camera by twist * dt (to first order), in its own frame.
        let dt = 1e-5;
        let q1: Vec<f64> = LOOK_DOWN
            .iter()
            .zip(out.qdot.iter())
            .map(|(q, v)| q + v * dt)
            .collect();
        let (c0, c1) = (chain.fk(&LOOK_DOWN).unwrap(), chain.fk(&q1).unwrap());
        let v = c0.rotation.inverse() * (c1.translation.vector - c0.translation.vector) / dt;
        let w = (c0.rotation.inverse() * c1.rotation).scaled_axis() / dt;
        assert!((v - twist.fixed_rows::<3>(0)).norm() < 1e-6, "{v}");
        assert!((w - twist.fixed_rows::<3>(3)).norm() < 1e-6, "{w}");
    }

    #[test]
    fn follows_the_twist_on_an_arm_with_prismatic_joints() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/tilted_arm.urdf");
        let chain = Chain::from_urdf_file(path, "world", "tool_tip").unwrap();
        let q = [0.2, 0.3, -0.4, 0.05, 0.6, -0.2];
        let twist = Vector6::new(0.01, 0.005, -0.01, 0.02, -0.01, 0.03);
        let out = resolved_rate(&chain, &q, &twist, 0.01, &RateOptions::default()).unwrap();
        assert!(out.limits_hit.is_empty() && out.damping == 0.0);
        assert!((out.achieved_twist - twist).norm() < 1e-12);
    }

    #[test]
    fn damping_grows_at_the_wrist_singularity_and_stays_bounded() {
        let chain = camera_chain();
        // Joint 5 (B) at zero aligns the axes of joints 4 and 6.
        let q = [0.2, 0.4, 0.3, 0.1, 0.0, 0.3];
        let twist = Vector6::new(0.0, 0.0, 0.0, 0.1, 0.1, 0.0);
        let opts = RateOptions::default();
        let out = resolved_rate(&chain, &q, &twist, 0.01, &opts).unwrap();
        assert!(out.min_singular_value < 1e-12);
        assert!((out.damping - opts.max_damping).abs() < 1e-9);
        assert!(out.qdot.iter().all(|v| v.is_finite()));
        assert!(out.qdot.amax() < 1.0 / opts.max_damping);
        // The plain pseudo-inverse would still answer, but the damped one moves less wildly near
        // (not at) the singularity.
        let near = [0.2, 0.4, 0.3, 0.1, 1e-4, 0.3];
        let damped = resolved_rate(&chain, &near, &twist, 0.01, &opts).unwrap();
        let undamped = resolved_rate(
            &chain,
            &near,
            &twist,
            0.01,
            &RateOptions {
                max_damping: 0.0,
                enforce_velocity_limits: false,
                enforce_position_limits: false,
                ..opts
            },
        )
        .unwrap();
        assert!(damped.damping > 0.0 && undamped.damping == 0.0);
        assert!(damped.qdot.norm() * 10.0 < undamped.qdot.norm());
        // Damping is continuous at the edge of the singular region.
        assert_eq!(opts.damping(opts.singular_region), 0.0);
        assert!(opts.damping(opts.singular_region * (1.0 - 1e-9)) < 1e-5);
    }

    #[test]
    fn velocity_limits_scale_all_joints_and_are_reported() {
        let chain = camera_chain();
        let twist = Vector6::new(0.0, 0.0, 0.0, 0.0, 0.0, 50.0);
        let free = resolved_rate(
            &chain,
            &LOOK_DOWN,
            &twist,
            1e-4,
            &RateOptions {
                enforce_velocity_limits: false,
                ..RateOptions::default()
            },
        )
        .unwrap();
        let out = resolved_rate(&chain, &LOOK_DOWN, &twist, 1e-4, &RateOptions::default()).unwrap();
        assert!(out.velocity_scale < 1.0);
        for (joint, v) in chain.joints().iter().zip(out.qdot.iter()) {
            assert!(v.abs() <= joint.limits.velocity * (1.0 + 1e-12));
        }
        assert!((&free.qdot * out.velocity_scale - &out.qdot).amax() < 1e-12);
        assert!(
            out.limits_hit
                .iter()
                .any(|h| h.kind == LimitKind::Velocity && h.joint == "joint_6_t")
        );
        // Same direction, smaller size.
        assert!((out.achieved_twist - twist * out.velocity_scale).norm() < 1e-9);
    }

    #[test]
    fn position_limits_stop_joints_at_the_limit_and_are_reported() {
        let chain = camera_chain();
        let lim = chain.limits();
        // Joint 5 (B) a hair below its upper limit; ask for a twist that drives it up.
        let mut q = LOOK_DOWN;
        q[4] = lim[4].upper - 1e-3;
        let jac = chain.jacobian_tip(&q).unwrap();
        let mut qdot_wanted = DVector::zeros(6);
        qdot_wanted[4] = 1.0;
        qdot_wanted[0] = 0.2;
        let twist_dyn = &jac * &qdot_wanted;
        let twist = Vector6::from_iterator(twist_dyn.iter().copied());
        let dt = 0.01;
        let out = resolved_rate(&chain, &q, &twist, dt, &RateOptions::default()).unwrap();
        let hit = out
            .limits_hit
            .iter()
            .find(|h| h.index == 4)
            .expect("joint 5 reported");
        assert_eq!(hit.kind, LimitKind::Upper);
        assert_eq!(hit.joint, "joint_5_b");
        for i in 0..6 {
            let next = q[i] + out.qdot[i] * dt;
            assert!(next <= lim[i].upper + 1e-12 && next >= lim[i].lower - 1e-12);
        }
        assert!((q[4] + out.qdot[4] * dt - lim[4].upper).abs() < 1e-12);
        // The other joints take over part of the twist: closer than with joint 5 just stopped.
        let mut stopped = qdot_wanted.clone();
        stopped[4] = out.qdot[4];
        let err_stopped = (&jac * &stopped - &twist_dyn).norm();
        let err_out = (out.achieved_twist - twist).norm();
        assert!(err_out < err_stopped, "{err_out} vs {err_stopped}");
    }

    #[test]
    fn bad_inputs_are_errors() {
        let chain = camera_chain();
        let twist = Vector6::zeros();
        let opts = RateOptions::default();
        assert!(matches!(
            resolved_rate(&chain, &[0.0; 5], &twist, 0.01, &opts),
            Err(RobotError::JointCount { .. })
        ));
        let mut q = LOOK_DOWN;
        q[1] = 3.0;
        assert!(matches!(
            resolved_rate(&chain, &q, &twist, 0.01, &opts),
            Err(RobotError::OutsideLimits { .. })
        ));
        let nan = Vector6::new(f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0);
        assert!(matches!(
            resolved_rate(&chain, &LOOK_DOWN, &nan, 0.01, &opts),
            Err(RobotError::NonFinite { .. })
        ));
        assert!(matches!(
            resolved_rate(&chain, &LOOK_DOWN, &twist, 0.0, &opts),
            Err(RobotError::InvalidOption { name: "dt", .. })
        ));
    }
}
