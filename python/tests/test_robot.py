"""Robot kinematics from Python: forward kinematics, the Jacobian (checked against finite
differences of fk, the definition of the geometric Jacobian), inverse kinematics, limits."""

import numpy as np
import pytest

import ibvs
from conftest import REPO


@pytest.fixture(scope="module")
def robot():
    return ibvs.Robot.from_urdf("builtin:motoman_upj", "base_link", "camera_optical_frame")


def test_names_limits_and_the_file_form(robot):
    assert robot.dof == 6 and robot.root == "base_link" and robot.tip == "camera_optical_frame"
    assert robot.joint_names == [f"joint_{k}" for k in ["1_s", "2_l", "3_u", "4_r", "5_b", "6_t"]]
    lower, upper, velocity = robot.limits[1]
    assert lower == pytest.approx(-np.pi / 4) and upper == pytest.approx(150 * np.pi / 180)
    assert velocity == pytest.approx(150 * np.pi / 180)
    from_file = ibvs.Robot.from_urdf(REPO / "robots" / "motoman_upj.urdf", "base_link",
                                     "camera_optical_frame")
    text = (REPO / "robots" / "motoman_upj.urdf").read_text()
    from_text = ibvs.Robot.from_urdf_str(text, "base_link", "camera_optical_frame")
    q = [0.1, 0.2, -0.3, 0.4, 0.5, -0.6]
    assert np.array_equal(from_file.fk(q), robot.fk(q))
    assert np.array_equal(from_text.fk(q), robot.fk(q))


def test_fk_is_a_rigid_transform_and_matches_fk_link(robot):
    q = np.array([0.3, 0.4, 0.2, -0.5, 1.0, 0.7])
    T = robot.fk(q)
    assert T.shape == (4, 4) and np.allclose(T[3], [0, 0, 0, 1])
    R = T[:3, :3]
    assert np.allclose(R.T @ R, np.eye(3), atol=1e-12) and np.linalg.det(R) == pytest.approx(1)
    assert np.array_equal(robot.fk_link(q, "camera_optical_frame"), T)
    # At zero the arm is straight: base 0.30 + 0.26 + 0.06 up, 0.15 + 0.26 + 0.09 forward.
    assert np.allclose(robot.fk(np.zeros(6))[:3, 3], [0.5, 0.0, 0.62], atol=1e-12)


def test_jacobian_is_the_derivative_of_fk(robot):
    """Geometric Jacobian [v; w]: v = d p_tip / dq, w from dR R^T (central differences)."""
    q = np.array([0.3, 0.4, 0.2, -0.5, 1.0, 0.7])
    J = robot.jacobian(q)
    assert J.shape == (6, 6)
    h = 1e-6
    for i in range(6):
        dq = np.zeros(6)
        dq[i] = h
        Tp, Tm = robot.fk(q + dq), robot.fk(q - dq)
        v = (Tp[:3, 3] - Tm[:3, 3]) / (2 * h)
        W = (Tp[:3, :3] - Tm[:3, :3]) / (2 * h) @ robot.fk(q)[:3, :3].T
        w = np.array([W[2, 1], W[0, 2], W[1, 0]])
        assert np.allclose(J[:3, i], v, atol=1e-7) and np.allclose(J[3:, i], w, atol=1e-7)
    # The tip-frame Jacobian is the same twist expressed in the tip frame.
    R = robot.fk(q)[:3, :3]
    Jt = robot.jacobian(q, frame="tip")
    assert np.allclose(Jt[:3], R.T @ J[:3], atol=1e-12)
    assert np.allclose(Jt[3:], R.T @ J[3:], atol=1e-12)


def test_ik_reaches_a_pose_fk_gives(robot):
    q = np.array([0.2, 0.5, 0.3, 0.1, 0.9, -0.4])
    goal = robot.fk(q)
    sol = robot.ik(goal, seed=q + 0.05)
    assert sol.position_residual < 1e-9 and sol.rotation_residual < 1e-9
    assert np.allclose(robot.fk(sol.q), goal, atol=1e-8)
    sol2 = robot.ik(goal)  # default seed: the middle of the joint ranges
    assert np.allclose(robot.fk(sol2.q), goal, atol=1e-8)
