//! Numerical inverse kinematics: joint values within the limits that put the tip at a target pose.
//!
//! Levenberg–Marquardt on the pose error `e = [p_target - p; log(R_target R^T)]` (root frame)
//! with the base-frame geometric Jacobian, each step projected onto the position limits;
//! restarts from seeded random joint values when a start stalls.

use nalgebra::{DMatrix, DVector, Isometry3, Matrix6, Vector6};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::chain::Chain;
use super::error::RobotError;

/// Tuning of [`ik`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkOptions {
    /// Accepted distance between the tip and the target position (m).
    pub position_tolerance: f64,
    /// Accepted rotation angle between the tip and the target orientation (rad).
    pub rotation_tolerance: f64,
    /// Iterations per start.
    pub max_iterations: usize,
    /// Random starts tried after the seed fails.
    pub restarts: usize,
    /// Seed of the random starts (the result is deterministic).
    pub rng_seed: u64,
}

impl Default for IkOptions {
    fn default() -> Self {
        Self {
            position_tolerance: 1e-9,
            rotation_tolerance: 1e-9,
            max_iterations: 200,
            restarts: 50,
            rng_seed: 0x1b5,
        }
    }
}

/// An inverse kinematics solution.
#[derive(Debug, Clone, PartialEq)]
pub struct IkSolution {
    /// Joint values (rad, m), in chain order, within the position limits.
    pub q: DVector<f64>,
    /// Distance between the reached tip position and the target (m).
    pub position_residual: f64,
    /// Rotation angle between the reached tip orientation and the target (rad).
    pub rotation_residual: f64,
    /// Iterations used, all starts together.
    pub iterations: usize,
    /// Starts tried (1 when the seed converged).
    pub attempts: usize,
}

/// Pose error `[p_target - p; log(R_target R^T)]` in the root frame.
fn pose_error(target: &Isometry3<f64>, pose: &Isometry3<f64>) -> Vector6<f64> {
    let dp = target.translation.vector - pose.translation.vector;
    let dr = (target.rotation * pose.rotation.inverse()).scaled_axis();
    Vector6::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z)
}

fn residuals(e: &Vector6<f64>) -> (f64, f64) {
    (e.fixed_rows::<3>(0).norm(), e.fixed_rows::<3>(3).norm())
}

/// Joint values that put the tip of `chain` at `target` (a pose in the root frame), starting
/// from `seed` (clamped into the limits).
///
/// Errors: a wrong number of seed values, a non-finite seed or target, and
/// [`RobotError::Unreachable`] (with the best residual found) when no start reaches the target
/// within the tolerances.
pub fn ik(
    chain: &Chain,
    target: &Isometry3<f64>,
    seed: &[f64],
    options: &IkOptions,
) -> Result<IkSolution, RobotError> {
    chain.check_joints(seed)?;
    let t = target.to_homogeneous();
    if !t.iter().all(|v| v.is_finite()) {
        return Err(RobotError::NonFinite {
            what: "IK target pose".to_string(),
        });
    }
    for (name, value) in [
        ("position_tolerance", options.position_tolerance),
        ("rotation_tolerance", options.rotation_tolerance),
    ] {
        if !(value.is_finite() && value > 0.0) {
            return Err(RobotError::InvalidOption {
                name,
                value,
                reason: "must be finite and > 0",
            });
        }
    }
    let limits = chain.limits();
    let mut rng = ChaCha8Rng::seed_from_u64(options.rng_seed);
    let mut start: Vec<f64> = seed.to_vec();
    chain.clamp_to_limits(&mut start);
    let mut best: Option<(f64, DVector<f64>, (f64, f64))> = None;
    let mut iterations = 0;
    for attempt in 0..=options.restarts {
        if attempt > 0 {
            for (value, lim) in start.iter_mut().zip(&limits) {
                // Continuous joints: one turn covers every orientation.
                let (lo, hi) = if lim.lower.is_finite() && lim.upper.is_finite() {
                    (lim.lower, lim.upper)
                } else {
                    (-std::f64::consts::PI, std::f64::consts::PI)
                };
                *value = rng.gen_range(lo..=hi);
            }
        }
        let (q, e, used) = solve_from(chain, target, &start, options)?;
        iterations += used;
        let (pos, rot) = residuals(&e);
        if pos <= options.position_tolerance && rot <= options.rotation_tolerance {
            return Ok(IkSolution {
                q,
                position_residual: pos,
                rotation_residual: rot,
                iterations,
                attempts: attempt + 1,
            });
        }
        let score = pos + rot;
        if best.as_ref().is_none_or(|b| score < b.0) {
            best = Some((score, q, (pos, rot)));
        }
    }
    let (pos, rot) = best.map(|b| b.2).unwrap_or((f64::INFINITY, f64::INFINITY));
    Err(RobotError::Unreachable {
        chain: chain.describe(),
        position_residual: pos,
        rotation_residual: rot,
        attempts: options.restarts + 1,
        position_tolerance: options.position_tolerance,
        rotation_tolerance: options.rotation_tolerance,
    })
}

/// One Levenberg–Marquardt run from `start`: `(q, final error, iterations)`.
fn solve_from(
    chain: &Chain,
    target: &Isometry3<f64>,
    start: &[f64],
    options: &IkOptions,
) -> Result<(DVector<f64>, Vector6<f64>, usize), RobotError> {
    let n = chain.dof();
    let mut q = DVector::from_column_slice(start);
    let kin = chain.fk_with_jacobians(q.as_slice())?;
    let mut jac = kin.jacobian;
    let mut e = pose_error(target, &kin.pose);
    let mut cost = e.norm_squared();
    // A target or a chain of 1e308 m: the error overflows and every step would be NaN, which
    // would then be blamed on a joint value nobody gave.
    if !cost.is_finite() {
        return Err(RobotError::NonFinite {
            what: format!(
                "{}: the error between the tip pose and the IK target",
                chain.describe()
            ),
        });
    }
    let mut mu = 1e-3;
    let mut used = 0;
    for _ in 0..options.max_iterations {
        let (pos, rot) = residuals(&e);
        if pos <= options.position_tolerance && rot <= options.rotation_tolerance {
            break;
        }
        used += 1;
        // dq = J^T (J J^T + mu I)^-1 e: a 6 x 6 solve for any number of joints.
        let jjt: Matrix6<f64> = Matrix6::from_iterator((&jac * jac.transpose()).iter().copied());
        let Some(y) = (jjt + Matrix6::identity() * mu).lu().solve(&e) else {
            mu *= 10.0;
            continue;
        };
        let y_dyn = DMatrix::from_column_slice(6, 1, y.as_slice());
        let dq = jac.transpose() * y_dyn;
        let mut trial: Vec<f64> = (0..n).map(|i| q[i] + dq[(i, 0)]).collect();
        chain.clamp_to_limits(&mut trial);
        if !trial.iter().all(|v| v.is_finite()) {
            // An overflowing step is a rejected step, not a joint value to refuse.
            mu *= 10.0;
            if mu > 1e6 {
                break;
            }
            continue;
        }
        let trial_kin = chain.fk_with_jacobians(&trial)?;
        let trial_e = pose_error(target, &trial_kin.pose);
        let trial_cost = trial_e.norm_squared();
        if trial_cost < cost {
            q = DVector::from_vec(trial);
            jac = trial_kin.jacobian;
            e = trial_e;
            cost = trial_cost;
            mu = (mu * 0.3).max(1e-12);
        } else {
            mu *= 10.0;
            if mu > 1e6 {
                break;
            }
        }
    }
    Ok((q, e, used))
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, Vector3};

    const UPJ: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/robots/motoman_upj.urdf");
    const TILTED: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/tilted_arm.urdf");

    fn random_q(chain: &Chain, rng: &mut ChaCha8Rng) -> Vec<f64> {
        chain
            .limits()
            .iter()
            .map(|l| {
                if l.lower.is_finite() {
                    rng.gen_range(l.lower..=l.upper)
                } else {
                    rng.gen_range(-3.0..3.0)
                }
            })
            .collect()
    }

    #[test]
    fn round_trips_on_both_fixtures() {
        let chains = [
            Chain::from_urdf_file(UPJ, "base_link", "camera_optical_frame").unwrap(),
            Chain::from_urdf_file(TILTED, "world", "tool_tip").unwrap(),
        ];
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let options = IkOptions::default();
        for chain in &chains {
            for _ in 0..20 {
                let q_true = random_q(chain, &mut rng);
                let target = chain.fk(&q_true).unwrap();
                let seed = vec![0.0; chain.dof()];
                let sol = ik(chain, &target, &seed, &options).unwrap();
                let reached = chain.fk(sol.q.as_slice()).unwrap();
                let dp = (reached.translation.vector - target.translation.vector).norm();
                let dr = reached.rotation.angle_to(&target.rotation);
                assert!(
                    dp <= 1e-9 && dr <= 1e-9,
                    "{}: {dp:e} m {dr:e} rad",
                    chain.describe()
                );
                assert!((dp - sol.position_residual).abs() < 1e-15);
                assert!((dr - sol.rotation_residual).abs() < 1e-12);
                chain.check_within_limits(sol.q.as_slice(), 0.0).unwrap();
            }
        }
    }

    #[test]
    fn places_the_camera_looking_down_at_the_table() {
        let chain = Chain::from_urdf_file(UPJ, "base_link", "camera_optical_frame").unwrap();
        // Optical axis straight down (world -z), 0.35 m above the table, in front of the robot.
        let target = Isometry3::from_parts(
            Translation3::new(0.40, 0.05, 0.35),
            nalgebra::UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI),
        );
        let sol = ik(&chain, &target, &[0.0; 6], &IkOptions::default()).unwrap();
        let pose = chain.fk(sol.q.as_slice()).unwrap();
        assert!((pose.rotation * Vector3::z() - Vector3::new(0.0, 0.0, -1.0)).norm() < 1e-9);
        assert!(sol.position_residual < 1e-9);
    }

    #[test]
    fn unreachable_targets_are_errors_with_the_residual() {
        let chain = Chain::from_urdf_file(UPJ, "base_link", "tool0").unwrap();
        // 2 m away: the arm reaches about 0.7 m.
        let target = Isometry3::translation(2.0, 0.0, 0.5);
        let options = IkOptions {
            restarts: 5,
            ..IkOptions::default()
        };
        match ik(&chain, &target, &[0.0; 6], &options) {
            Err(RobotError::Unreachable {
                position_residual,
                attempts,
                ref chain,
                ..
            }) => {
                assert!(position_residual > 1.0, "{position_residual}");
                assert_eq!(attempts, 6);
                assert!(chain.contains("motoman_upj.urdf"));
            }
            other => panic!("expected Unreachable, got {other:?}"),
        }
        assert!(matches!(
            ik(&chain, &target, &[0.0; 4], &options),
            Err(RobotError::JointCount { .. })
        ));
    }
}
