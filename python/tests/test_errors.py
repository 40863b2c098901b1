"""Every error case of the binding: a Python exception naming the argument or the layer,
never a crash of the interpreter."""

import numpy as np
import pytest

import ibvs


def frame(h=48, w=64):
    f = np.full((h, w), 180, np.uint8)
    f[10:30, 10:40] = 30
    return f


@pytest.fixture(scope="module")
def fe():
    return ibvs.FrontEnd("cpu", radius=2)


def test_exception_classes_form_one_tree():
    for cls in [ibvs.VisionError, ibvs.BackendError, ibvs.FeatureError, ibvs.RobotError,
                ibvs.ControlError, ibvs.ServoError, ibvs.SimError]:
        assert issubclass(cls, ibvs.Error) and cls is not ibvs.Error
    assert issubclass(ibvs.Error, Exception)


@pytest.mark.parametrize("bad, kind, words", [
    (frame().astype(np.float64), TypeError, "dtype float64"),
    (frame().astype(np.uint16), TypeError, "dtype uint16"),
    (np.zeros((4, 48, 64), np.uint8), ValueError, "3-D"),
    (np.zeros((48, 64, 3), np.uint8), ValueError, "3-D"),
    (np.zeros(64, np.uint8), ValueError, "1-D"),
    (frame()[:, ::2], ValueError, "not C-contiguous"),
    (np.asfortranarray(frame()), ValueError, "not C-contiguous"),
    (frame().tolist(), TypeError, "numpy.ndarray"),
    ("frame.png", TypeError, "numpy.ndarray"),
])
def test_bad_frames_name_the_argument(fe, bad, kind, words):
    for call in (fe.moments, fe.stages):
        with pytest.raises(kind, match=r"^frame: ") as e:
            call(bad)
        assert words in str(e.value)


def test_bad_batches_name_the_argument(fe):
    with pytest.raises(ValueError, match=r"^frames: a 2-D"):
        fe.moments_batch(frame())
    with pytest.raises(TypeError, match=r"^frames: dtype int32"):
        fe.moments_batch(np.zeros((2, 8, 8), np.int32))
    with pytest.raises(ValueError, match=r"^frames: .*not C-contiguous"):
        fe.moments_batch(np.zeros((2, 8, 16), np.uint8)[:, :, ::2])


def test_frames_the_front_end_refuses_are_vision_errors(fe):
    with pytest.raises(ibvs.VisionError, match="black"):
        fe.moments(np.zeros((20, 20), np.uint8))
    with pytest.raises(ibvs.VisionError):
        fe.moments(np.zeros((0, 20), np.uint8))
    frames = np.stack([frame(), np.zeros((48, 64), np.uint8)])
    with pytest.raises(ibvs.VisionError, match=r"^frames\[1\]: "):
        fe.moments_batch(frames)


def test_undefined_features_are_feature_errors(fe):
    f = np.full((40, 40), 200, np.uint8)
    f[10:30, 10:30] = 20  # a square: alpha undefined (mu11 = 0, mu20 = mu02)
    r = ibvs.FrontEnd("cpu", radius=0, speckle_radius=0).moments(f)
    with pytest.raises(ibvs.FeatureError, match="alpha|orientation"):
        r.features()
    with pytest.raises(ValueError, match=r"^principal: "):
        fe.moments(frame()).features(principal=(float("nan"), 0.0))


def test_bad_front_end_arguments():
    with pytest.raises(ValueError, match=r"^backend: \"cuda\""):
        ibvs.FrontEnd("cuda")
    with pytest.raises(ValueError, match=r"^radius: -1 "):
        ibvs.FrontEnd("cpu", radius=-1)
    with pytest.raises(ValueError, match=r"^speckle_radius: 5000 "):
        ibvs.FrontEnd("cpu", speckle_radius=5000)
    with pytest.raises(ValueError, match=r"^object: \"grey\""):
        ibvs.FrontEnd("cpu", object="grey")
    with pytest.raises(ValueError, match=r"^batch: "):
        ibvs.FrontEnd("cpu", batch=0)
    with pytest.raises(TypeError):
        ibvs.FrontEnd("cpu", radius="ten")


@pytest.fixture(scope="module")
def robot():
    return ibvs.Robot.from_urdf("builtin:motoman_upj", "base_link", "camera_optical_frame")


def test_bad_joints_name_the_argument(robot):
    q = np.zeros(6)
    with pytest.raises(ValueError, match=r"^q: 5 values, expected 6 \(joint_1_s"):
        robot.fk(q[:5])
    bad = q.copy()
    bad[2] = np.nan
    with pytest.raises(ValueError, match=r"^q: element 2 \(joint_3_u\) is NaN"):
        robot.fk(bad)
    bad[2] = np.inf
    with pytest.raises(ValueError, match=r"^q: element 2 \(joint_3_u\) is inf"):
        robot.jacobian(bad)
    with pytest.raises(TypeError, match=r"^q: expected a sequence of numbers"):
        robot.fk("000000")
    with pytest.raises(TypeError, match=r"^q: "):
        robot.fk(None)
    with pytest.raises(ValueError, match=r"^seed: 7 values"):
        robot.ik(robot.fk(q), seed=np.zeros(7))
    with pytest.raises(ValueError, match=r"^frame: "):
        robot.jacobian(q, frame="world")


def test_bad_poses_name_the_argument(robot):
    with pytest.raises(ValueError, match=r"^pose: expected a 4x4"):
        robot.ik(np.eye(3))
    bent = np.eye(4)
    bent[0, 0] = 2.0
    with pytest.raises(ValueError, match=r"^pose: the upper-left 3x3 block is not a rotation"):
        robot.ik(bent)
    mirrored = np.diag([1.0, 1.0, -1.0, 1.0])
    with pytest.raises(ValueError, match=r"^pose: the upper-left 3x3 block is not a rotation"):
        robot.ik(mirrored)
    far = np.eye(4)
    far[:3, 3] = [5.0, 0.0, 0.0]
    with pytest.raises(ibvs.RobotError, match="reach"):
        robot.ik(far)


def test_robot_errors_carry_the_cause_chain(tmp_path):
    with pytest.raises(ibvs.RobotError, match="no/such.urdf"):
        ibvs.Robot.from_urdf("no/such.urdf", "base_link", "tool0")
    with pytest.raises(ibvs.RobotError, match="nowhere"):
        ibvs.Robot.from_urdf("builtin:motoman_upj", "base_link", "nowhere")
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'/><joint name='j' type='revolute'>"
                   "<parent link='a'/><child link='b'/></joint></robot>")
    with pytest.raises(ibvs.RobotError) as e:
        ibvs.Robot.from_urdf(bad, "a", "b")
    assert str(bad) in str(e.value) and ": " in str(e.value)


def test_scenario_errors(tmp_path):
    with pytest.raises(ibvs.SimError, match="no built-in scenario or file named `nope`"):
        ibvs.Scenario.load("nope")
    bad = tmp_path / "bad.toml"
    bad.write_text("name = 'x'\n[camera]\nwidth = 0\n")
    with pytest.raises(ibvs.SimError, match="bad.toml"):
        ibvs.Scenario.load(bad)
    with pytest.raises(TypeError, match=r"^name_or_path: "):
        ibvs.Scenario.load(3)


def test_servo_errors(robot):
    sc = ibvs.Scenario.load("task1")
    servo = ibvs.Servo.from_scenario(sc, front_end=ibvs.FrontEnd("cpu"))
    taught = sc.render(sc.taught_joints)
    with pytest.raises(ibvs.ServoError, match="not taught"):
        servo.step(taught, sc.taught_joints)
    with pytest.raises(ibvs.ServoError, match="front end"):
        servo.teach(np.full((480, 640), 200, np.uint8), sc.taught_joints)
    with pytest.raises(ValueError, match=r"^q: 5 values"):
        servo.teach(taught, sc.taught_joints[:5])
    servo.teach(taught, sc.taught_joints)
    with pytest.raises(ValueError, match=r"^frame: a 320x240 frame .* taught on 640x480"):
        servo.step(np.ascontiguousarray(taught[:240, :320]), sc.initial_joints)
    nan = sc.initial_joints.copy()
    nan[0] = np.nan
    with pytest.raises(ValueError, match=r"^q: element 0 \(joint_1_s\) is NaN"):
        servo.step(taught, nan)
    with pytest.raises(TypeError, match=r"^frame: dtype float32"):
        servo.step(taught.astype(np.float32), sc.initial_joints)
    cam = (1081.0, 319.5, 239.5)
    with pytest.raises(ValueError, match=r"^method: \"visp\""):
        ibvs.Servo(robot, cam, method="visp")
    with pytest.raises(ValueError, match=r"^method: \"points-ideal\""):
        ibvs.Servo(robot, cam, method="points-ideal")
    with pytest.raises(ValueError, match=r"^camera: "):
        ibvs.Servo(robot, (0.0, 319.5, 239.5))
    with pytest.raises(ValueError, match=r"^settings: .*unknown field `gian`"):
        ibvs.Servo(robot, cam, settings={"gian": 1})
    with pytest.raises(ibvs.ControlError, match=r"^settings: .*gains.stage2"):
        ibvs.Servo(robot, cam, settings={"gains": {"stage2": -1.0}})
    with pytest.raises(ValueError, match=r"^dt: "):
        ibvs.Servo(robot, cam, dt=0.0)
