"""The PyBullet example (an independent simulator's kinematics and renderer) converges on
task 1 within 5 mm / 1 degree, and PyBullet's pixels are where the pinhole model puts them."""

import importlib.util

from conftest import REPO


def load_example():
    path = REPO / "python" / "examples" / "pybullet_servo.py"
    spec = importlib.util.spec_from_file_location("pybullet_servo", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_task1_converges_in_pybullet():
    r = load_example().run("task1", backend="cpu", verbose=False)
    assert r["stop"] == "converged", r["detail"]
    assert r["translation_mm"] < 5.0 and r["rotation_deg"] < 1.0, r
    # PyBullet's forward kinematics is ibvs's (to float32 rounding).
    assert r["fk_gap"] < 1e-6
    # The corrected projection puts the target where the pinhole model does; the plain
    # symmetric one is half a pixel off in both axes (TinyRenderer samples pixel corners).
    assert abs(r["pixel_offset"]).max() < 0.01, r["pixel_offset"]
    assert abs(abs(r["pixel_offset_symmetric"]) - 0.5).max() < 0.01
