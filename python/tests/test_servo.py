"""The servo and the simulator from Python: `simulate` returns summary.json's content, and a
loop written in Python on Servo.from_scenario and the simulator's renderer runs exactly the
simulator's loop (same iterations, stop, features)."""

import json
import subprocess

import numpy as np
import pytest

import ibvs


def pose_error(robot, q, taught):
    a, b = robot.fk(q), robot.fk(taught)
    d = np.linalg.norm(a[:3, 3] - b[:3, 3])
    r = b[:3, :3].T @ a[:3, :3]
    return d, np.degrees(np.arccos(np.clip((np.trace(r) - 1) / 2, -1, 1)))


def test_simulate_returns_the_summary(cli, tmp_path):
    sc = ibvs.Scenario.load("task1")
    s = ibvs.simulate(sc, backend="cpu")
    out = tmp_path / "run"
    cli("run", "task1", "--backend", "cpu", "--out", out, "--no-animation")
    written = json.loads((out / "summary.json").read_text())
    assert s == written
    assert s["converged"] and s["stop"] == "converged" and s["feature_names"][3] == "alpha_deg"


def test_a_python_loop_on_the_servo_is_the_simulators_loop():
    for name in ["task1", "task2"]:
        sc = ibvs.Scenario.load(name)
        summary = ibvs.simulate(sc, backend="cpu")
        servo = ibvs.Servo.from_scenario(sc, front_end=sc.front_end("cpu"))
        assert servo.method == sc.method == "thesis"
        desired, depth = servo.teach(sc.render(sc.taught_joints, 0), sc.taught_joints)
        assert np.allclose(desired[[0, 1, 2, 4, 5]], np.array(summary["desired_features"])[[0, 1, 2, 4, 5]])
        q = sc.initial_joints.copy()
        for it in range(sc.max_iterations):
            tick = servo.step(sc.render(q, it + 1), q)
            assert tick.iteration == it
            if tick.stop is not None:
                break
            assert tick.qdot.shape == (6,) and tick.stage in (2, 3, 4)
            q = q + tick.qdot * sc.dt
        assert tick.stop.cause == summary["stop"] == "converged"
        assert tick.converged and tick.stop.detail == summary["reason"]
        assert it + 1 == summary["iterations"]
        f = tick.features.copy()
        f[3] = np.degrees(f[3])
        assert np.array_equal(f, np.array(summary["final_features"]))
        d, r = pose_error(sc.robot, q, sc.taught_joints)
        assert d < 0.005 and r < 1.0


def test_a_servo_built_from_a_robot_and_camera():
    sc = ibvs.Scenario.load("task1")
    robot = sc.robot
    servo = ibvs.Servo(robot, sc.camera_model, method="thesis",
                       settings={"gains": {"stage2": 2.5, "stage3": 2.5, "stage4": 2.5},
                                 "thresholds": {"stage3_s": 5e-4, "stage4_s": 1e-4}},
                       dt=sc.dt, front_end=ibvs.FrontEnd("cpu"))
    servo.teach(sc.render(sc.taught_joints), sc.taught_joints)
    q = sc.initial_joints.copy()
    for it in range(sc.max_iterations):
        tick = servo.step(sc.render(q, it + 1), q)
        if tick.stop is not None:
            break
        q = q + tick.qdot * sc.dt
    assert tick.stop.cause == "converged", tick.stop.detail
    d, r = pose_error(robot, q, sc.taught_joints)
    assert d < 0.005 and r < 1.0
    tahri = ibvs.Servo(robot, sc.camera_model, method="tahri", front_end=ibvs.FrontEnd("cpu"))
    assert tahri.method == "tahri"


def test_a_lost_object_is_a_stop_not_an_exception():
    sc = ibvs.Scenario.load("task1")
    servo = ibvs.Servo.from_scenario(sc, front_end=sc.front_end("cpu"))
    servo.teach(sc.render(sc.taught_joints), sc.taught_joints)
    tick = servo.step(np.full(sc.render(sc.taught_joints).shape, 200, np.uint8), sc.initial_joints)
    assert tick.qdot is None and tick.stop.cause == "object_lost"
    assert "iteration 0" in tick.stop.detail and tick.stage is None


def test_the_tick_carries_the_view_the_law_used():
    sc = ibvs.Scenario.load("task1")
    # A fifth of the way from the taught joints to the start: the whole target is in view.
    q = sc.taught_joints + 0.2 * (sc.initial_joints - sc.taught_joints)
    taught, first = sc.render(sc.taught_joints, 0), sc.render(q, 1)
    points = ibvs.Servo(sc.robot, sc.camera_model, method="points", front_end=ibvs.FrontEnd("cpu"))
    points.teach(taught, sc.taught_joints)
    tick = points.step(first, q)
    assert tick.stop is None, tick.stop.detail
    assert tick.corners.shape == (4, 2) and tick.mask.shape == first.shape
    # The mask is the front end's, and the corners lie near the target's true projection.
    assert np.array_equal(tick.mask, ibvs.FrontEnd("cpu").stages(first).mask)
    truth = sc.project(q)
    for c in tick.corners:
        assert np.min(np.linalg.norm(truth - c, axis=1)) < 5.0
    assert tick.object_pixels == int(np.count_nonzero(tick.mask))
    thesis = ibvs.Servo.from_scenario(sc, front_end=ibvs.FrontEnd("cpu"))
    thesis.teach(taught, sc.taught_joints)
    t = thesis.step(first, q)
    assert t.corners is None and t.mask is None and t.object_pixels > 1000


def test_a_measured_depth_servo_takes_its_depth():
    sc = ibvs.Scenario.load("task1")
    servo = ibvs.Servo(sc.robot, sc.camera_model, depth="measured", front_end=ibvs.FrontEnd("cpu"))
    taught = sc.render(sc.taught_joints)
    with pytest.raises(ibvs.ServoError, match="measured"):
        servo.teach(taught, sc.taught_joints)
    with pytest.raises(ValueError, match=r"^depth: -1"):
        servo.teach(taught, sc.taught_joints, depth=-1.0)
    features, depth = servo.teach(taught, sc.taught_joints, depth=0.3483)
    assert depth == 0.3483
    first = sc.render(sc.initial_joints, 1)
    assert servo.step(first, sc.initial_joints).stop.cause == "no_depth"
    tick = servo.step(first, sc.initial_joints, depth=0.42)
    assert tick.stop is None and tick.depth == 0.42
    with pytest.raises(ValueError, match=r"^depth: "):
        ibvs.Servo(sc.robot, sc.camera_model, depth="sonar")
