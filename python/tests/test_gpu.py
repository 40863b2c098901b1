"""The GPU backend from Python, bit-exact with the CPU path; with IBVS_REQUIRE_GPU=1 (CI, on
Mesa's lavapipe) a missing adapter fails instead of skipping."""

import os

import numpy as np
import pytest

import ibvs


@pytest.fixture(scope="module")
def gpu():
    try:
        return ibvs.FrontEnd("gpu", radius=6, batch=4)
    except ibvs.BackendError as e:
        if os.environ.get("IBVS_REQUIRE_GPU") == "1":
            pytest.fail(f"IBVS_REQUIRE_GPU=1 but the GPU backend does not open: {e}")
        pytest.skip(f"no GPU adapter ({e}); set IBVS_REQUIRE_GPU=1 to make this a failure")


def test_gpu_equals_cpu_frame_by_frame_and_in_one_batch(gpu, random_frames):
    assert gpu.backend == "gpu" and gpu.notice.startswith("GPU adapter: ")
    cpu = ibvs.FrontEnd("cpu", radius=6)
    for frame in random_frames:
        a, b = gpu.moments(frame), cpu.moments(frame)
        assert (a.m, a.threshold, a.sum) == (b.m, b.threshold, b.sum)
        sg, sc = gpu.stages(frame), cpu.stages(frame)
        for name in ["closed", "enhanced", "binary", "mask"]:
            assert np.array_equal(getattr(sg, name), getattr(sc, name)), name
    stack = np.stack([f for f in random_frames if f.shape == (480, 640)] * 4)
    batch = gpu.moments_batch(stack)  # 4 frames = the batch: one submission
    assert [r.m for r in batch] == [cpu.moments(f).m for f in stack]


def test_gpu_errors_are_per_frame(gpu):
    stack = np.full((3, 48, 64), 200, np.uint8)
    stack[0, 10:34, 10:44] = 20
    stack[2, 10:34, 10:44] = 20
    stack[1] = 0
    with pytest.raises(ibvs.VisionError, match=r"^frames\[1\]: "):
        gpu.moments_batch(stack)
