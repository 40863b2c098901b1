#!/usr/bin/env python3
"""The same frames through OpenCV's pipeline and through ibvs (the fast CPU path, the GPU
where one is present): time per frame side by side, and whether threshold and moments agree.

OpenCV's pipeline is the front end written with its primitives: the closing with the disk
{dx^2 + dy^2 <= r^2} as kernel (OpenCV's border rule is ibvs's), the exact integer gain of
eq. 2.7 as a 511-entry table on I + C, THRESH_OTSU (inverted: a dark object), the opening by
the speckle disk, cv2.moments (orders <= 3; ibvs has them to order 6, exact integers). The
frames: the scenarios' rendered views, the repository's sample frame and random ellipses.

    python python/examples/opencv_compare.py [--frames 40] [--threads 1]
"""

import argparse
import pathlib
import time

import cv2
import numpy as np

import ibvs

REPO = pathlib.Path(__file__).resolve().parents[2]


def disk(r):
    y, x = np.mgrid[-r:r + 1, -r:r + 1]
    return (x * x + y * y <= r * r).astype(np.uint8)


class OpenCvPipeline:
    """ibvs's front end written with OpenCV's primitives."""

    def __init__(self, radius=10, speckle_radius=2):
        self.close = disk(radius)
        self.open = disk(speckle_radius) if speckle_radius else None
        self.v = np.arange(511, dtype=np.int64)

    def __call__(self, img):
        c = cv2.morphologyEx(img, cv2.MORPH_CLOSE, self.close)
        s, n = int(img.sum(dtype=np.uint64)), img.size
        table = np.minimum(255, (2 * 255 * n * self.v + s) // (2 * s)).astype(np.uint8)
        e = np.take(table, cv2.add(img, c, dtype=cv2.CV_16U))
        t, b = cv2.threshold(e, 0, 255, cv2.THRESH_BINARY_INV | cv2.THRESH_OTSU)
        if self.open is not None:
            b = cv2.morphologyEx(b, cv2.MORPH_OPEN, self.open)
        return int(t), cv2.moments(b, binaryImage=True)


def frames(n_random):
    """VGA frames: every built-in scenario at its taught and initial joints, the sample
    frame, and `n_random` ellipses on an uneven, noisy background."""
    out = []
    for name in ibvs.Scenario.builtin():
        sc = ibvs.Scenario.load(name)
        if sc.image_size != (640, 480):
            continue
        out += [sc.render(sc.taught_joints, 0), sc.render(sc.initial_joints, 1)]
    sample = cv2.imread(str(REPO / "tests" / "data" / "sample_frame.png"), cv2.IMREAD_GRAYSCALE)
    if sample is not None and sample.shape == (480, 640):
        out.append(sample)
    rng = np.random.default_rng(7)
    v, u = np.mgrid[0:480, 0:640]
    for _ in range(n_random):
        cu, cv_ = rng.uniform(200, 440), rng.uniform(150, 330)
        a, b, th = rng.uniform(40, 120), rng.uniform(30, 90), rng.uniform(0, np.pi)
        x = (u - cu) * np.cos(th) + (v - cv_) * np.sin(th)
        y = -(u - cu) * np.sin(th) + (v - cv_) * np.cos(th)
        bg = 150 + 60 * u / 640 + rng.normal(0, 8, u.shape)
        img = np.where((x / a) ** 2 + (y / b) ** 2 <= 1, 45 + rng.normal(0, 8, u.shape), bg)
        out.append(np.clip(np.rint(img), 0, 255).astype(np.uint8))
    return out


def best_ms(fn, frames, repeats=3):
    """The best over `repeats` passes of the mean time per frame (ms)."""
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        for f in frames:
            fn(f)
        best = min(best, (time.perf_counter() - t0) / len(frames) * 1e3)
    return best


def agree(fe, ocv, frames):
    """How many frames give the same threshold and the same moments of orders <= 3."""
    same_t = same_m = 0
    for f in frames:
        r = fe.moments(f)
        t, m = ocv(f)
        same_t += r.threshold == t
        same_m += all(m[f"m{p}{q}"] == float(r.m[p][q]) for p in range(4) for q in range(4 - p))
    return same_t, same_m


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--frames", type=int, default=40, help="random frames besides the scenes")
    ap.add_argument("--threads", type=int, default=1, help="OpenCV's threads (cv2.setNumThreads)")
    args = ap.parse_args()
    cv2.setNumThreads(args.threads)
    fs = frames(args.frames)
    ocv = OpenCvPipeline()
    rows = [("OpenCV", ocv, None)]
    cpu = ibvs.FrontEnd("cpu")
    rows.append(("ibvs cpu", cpu.moments, cpu))
    try:
        gpu = ibvs.FrontEnd("gpu")
        adapter = gpu.notice.split(": ", 1)[-1].split(" (")[0]
        rows.append((f"ibvs gpu ({adapter})", gpu.moments, gpu))
        stack = np.stack(fs)
        rows.append(("ibvs gpu, moments_batch", None, gpu))
    except ibvs.BackendError as e:
        print(f"no GPU: {e}")
    print(f"{len(fs)} VGA frames; OpenCV {cv2.__version__} on {args.threads} thread(s); "
          f"ibvs {ibvs.__version__}")
    base = None
    width = max(len(label) for label, _, _ in rows)
    print(f"{'':<{width}} {'ms/frame':>9} {'x OpenCV':>9}  threshold / moments (<= 3) agree")
    for label, fn, fe in rows:
        if fn is None:
            t0 = time.perf_counter()
            fe.moments_batch(stack)
            ms = (time.perf_counter() - t0) / len(fs) * 1e3
        else:
            fn(fs[0])  # warm-up: buffers, caches, pipelines
            ms = best_ms(fn, fs)
        base = base or ms
        agreement = ""
        if fe is not None:
            t, m = agree(fe, ocv, fs)
            agreement = f"{t}/{len(fs)} and {m}/{len(fs)}"
        print(f"{label:<{width}} {ms:9.3f} {ms / base:9.2f}  {agreement}")


if __name__ == "__main__":
    main()
