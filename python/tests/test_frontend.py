"""The front end from Python: bit-exact against `ibvs features --json`, against OpenCV's
moments and Otsu threshold, across backends, batches and stages; the GIL released."""

import json
import threading
import time

import cv2
import numpy as np
import pytest

import ibvs
from conftest import REPO


def write_png(tmp_path, name, frame):
    path = tmp_path / name
    assert cv2.imwrite(str(path), frame)
    return path


def check_against_cli(cli, path, frame, radius=10, speckle_radius=2):
    out = json.loads(
        cli("features", path, "--json", "--backend", "cpu", "--radius", radius,
            "--speckle-radius", speckle_radius)
    )
    r = ibvs.FrontEnd("cpu", radius=radius, speckle_radius=speckle_radius).moments(frame)
    assert (r.width, r.height) == (out["width"], out["height"])
    assert r.threshold == out["threshold"]
    for order in range(7):
        for p in range(order + 1):
            q = order - p
            assert r.m[p][q] == out["moments"][f"m{p}{q}"], f"m{p}{q}"
    assert r.object_pixels == out["moments"]["m00"]
    mu = r.central
    for key, value in out["central"].items():
        p, q = int(key[2]), int(key[3])
        assert mu[p][q] == value, key  # the same float, bit for bit
    f = r.features().to_dict()
    for name in ibvs.ThesisFeatures.NAMES:
        assert f[name] == out["features"]["thesis"][name], name


def test_bit_exact_with_the_cli_on_the_repository_frame(cli, tmp_path):
    path = REPO / "tests" / "data" / "sample_frame.png"
    frame = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    check_against_cli(cli, path, frame)


def test_bit_exact_with_the_cli_on_scenario_frames(cli, tmp_path):
    for name in ["task1", "task3", "task4", "uneven", "speckles"]:
        sc = ibvs.Scenario.load(name)
        for k, q in enumerate([sc.taught_joints, sc.initial_joints]):
            frame = sc.render(q, index=k)
            check_against_cli(cli, write_png(tmp_path, f"{name}_{k}.png", frame), frame)


def test_bit_exact_with_the_cli_on_random_frames(cli, tmp_path, random_frames):
    for k, frame in enumerate(random_frames):
        path = write_png(tmp_path, f"random{k}.png", frame)
        check_against_cli(cli, path, frame, radius=[10, 3, 6, 2, 1][k], speckle_radius=k % 3)


def test_cv2_moments_of_the_mask_and_otsu_agree(random_frames):
    fe = ibvs.FrontEnd("cpu")
    for frame in random_frames:
        s = fe.stages(frame)
        r = fe.moments(frame)
        # OpenCV's moments of the same mask, orders <= 3 (cv2 stops there); exact in doubles.
        cm = cv2.moments(s.mask, binaryImage=True)
        for p in range(4):
            for q in range(4 - p):
                assert cm[f"m{p}{q}"] == float(r.m[p][q]), f"m{p}{q}"
        for key in ["mu20", "mu11", "mu02", "mu30", "mu21", "mu12", "mu03"]:
            p, q = int(key[2]), int(key[3])
            assert r.central[p][q] == pytest.approx(cm[key], rel=1e-9, abs=1e-6 * cm["m00"] ** 2)
        # Otsu's threshold on the enhanced frame: cv2 returns the same level.
        t, binary = cv2.threshold(s.enhanced, 0, 255, cv2.THRESH_BINARY_INV | cv2.THRESH_OTSU)
        assert int(t) == r.threshold == s.threshold
        # Dark object: object = E <= t, which is cv2's inverted binary threshold at t.
        assert np.array_equal(binary, s.binary)


def test_backends_batches_and_stages_agree(random_frames):
    cpu = ibvs.FrontEnd("cpu", radius=4)
    ref = ibvs.FrontEnd("reference", radius=4)
    frames = np.stack([f for f in random_frames if f.shape == (480, 640)] * 3)
    batch = cpu.moments_batch(frames)
    assert len(batch) == 3
    for frame, b in zip(frames, batch):
        a, c = cpu.moments(frame), ref.moments(frame)
        assert a.m == b.m == c.m and a.threshold == b.threshold == c.threshold
        mask = cpu.stages(frame).mask
        assert int(np.count_nonzero(mask)) == a.object_pixels
        v, u = np.nonzero(mask)
        assert int(u.astype(np.int64).sum()) == a.m[1][0]
        assert int((v.astype(np.int64) ** 2).sum()) == a.m[0][2]


def test_results_carry_gain_sum_and_features():
    frame = np.full((60, 80), 200, np.uint8)
    frame[20:40, 30:60] = 40
    r = ibvs.FrontEnd("cpu", radius=0, speckle_radius=0).moments(frame)
    assert r.sum == int(frame.astype(np.int64).sum())
    assert r.gain == pytest.approx(255 * frame.size / r.sum)
    assert r.object_pixels == 600
    f = r.features()
    assert f.xg == pytest.approx(44.5 - 39.5) and f.yg == pytest.approx(29.5 - 29.5)
    assert f.area == 600 and f.alpha == pytest.approx(0.0)
    g = r.features(principal=(0.0, 0.0))
    assert g.xg == pytest.approx(44.5) and np.allclose(g.to_array()[2:], f.to_array()[2:])


def test_frames_are_read_in_place_and_untouched():
    frame = np.full((48, 64), 180, np.uint8)
    frame[10:30, 10:40] = 30
    frame.setflags(write=False)  # a read-only array is accepted (never written)
    before = frame.copy()
    ibvs.FrontEnd("cpu", radius=2).moments(frame)
    assert np.array_equal(frame, before)
    view = np.full((100, 64), 180, np.uint8)[10:58]  # a C-contiguous slice of rows
    view[10:30, 10:40] = 30
    assert view.flags.c_contiguous and not view.flags.owndata
    assert ibvs.FrontEnd("cpu", radius=2).moments(view).m == ibvs.FrontEnd(
        "cpu", radius=2).moments(frame).m


def test_the_gil_is_released_while_a_frame_is_processed():
    rng = np.random.default_rng(5)
    from conftest import blob_frame

    frame = blob_frame(rng, 1024, 1024)
    fe = ibvs.FrontEnd("reference", radius=12)  # slow on purpose: hundreds of ms a frame
    t0 = time.perf_counter()
    fe.moments(frame)
    one = time.perf_counter() - t0
    done = threading.Event()

    def work():
        fe.moments(frame)
        done.set()

    stamps = []
    th = threading.Thread(target=work)
    th.start()
    while not done.is_set():
        stamps.append(time.perf_counter())
    th.join()
    gaps = np.diff(stamps)
    # With the GIL held for the whole call, this loop would stop for about `one` seconds.
    assert len(stamps) > 100 and gaps.max() < one / 2, (one, gaps.max(), len(stamps))
