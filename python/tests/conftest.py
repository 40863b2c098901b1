"""Shared fixtures: the repository, the `ibvs` command-line tool, frames to check."""

import os
import pathlib
import shutil
import subprocess

import numpy as np
import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]


def ibvs_bin() -> pathlib.Path:
    """The `ibvs` binary the tests compare against: $IBVS_BIN, else the repository's build."""
    if os.environ.get("IBVS_BIN"):
        return pathlib.Path(os.environ["IBVS_BIN"])
    for profile in ("debug", "release"):
        p = REPO / "target" / profile / "ibvs"
        if p.exists():
            return p
    found = shutil.which("ibvs")
    if found:
        return pathlib.Path(found)
    pytest.fail(
        "no ibvs binary: build it with `cargo build --locked --bin ibvs` or set IBVS_BIN"
    )


@pytest.fixture(scope="session")
def cli():
    """Runs `ibvs ARGS...` and returns its stdout (fails the test on a non-zero exit)."""
    exe = ibvs_bin()

    def run(*args):
        r = subprocess.run([str(exe), *map(str, args)], capture_output=True, text=True)
        assert r.returncode == 0, f"ibvs {' '.join(map(str, args))}: {r.stderr}"
        return r.stdout

    return run


def blob_frame(rng: np.random.Generator, h: int, w: int) -> np.ndarray:
    """A random frame: a noisy, unevenly lit background and a dark random ellipse."""
    v, u = np.mgrid[0:h, 0:w]
    bg = 150 + 60 * rng.random() * (u / w) + rng.normal(0, 6, (h, w))
    cu, cv = rng.uniform(0.3, 0.7) * w, rng.uniform(0.3, 0.7) * h
    side = min(h, w)  # wider than the closing's disk (r <= 10), else the closing erases it
    a, b = rng.uniform(0.15, 0.3) * side, rng.uniform(0.15, 0.3) * side
    th = rng.uniform(0, np.pi)
    x = (u - cu) * np.cos(th) + (v - cv) * np.sin(th)
    y = -(u - cu) * np.sin(th) + (v - cv) * np.cos(th)
    inside = (x / a) ** 2 + (y / b) ** 2 <= 1
    img = np.where(inside, rng.uniform(20, 80) + rng.normal(0, 6, (h, w)), bg)
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


@pytest.fixture(scope="session")
def random_frames():
    rng = np.random.default_rng(24)
    sizes = [(480, 640), (97, 131), (240, 320), (100, 500), (301, 120)]
    return [blob_frame(rng, h, w) for (h, w) in sizes]
