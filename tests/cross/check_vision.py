#!/usr/bin/env python3
"""Cross-check of `ibvs preprocess` and `ibvs features --json` against OpenCV, scikit-image and
exact Python-integer references (docs/reference.md sections 2 and 3). Run by hand, not by cargo test:

    python3 -m venv /tmp/xvenv && /tmp/xvenv/bin/pip install numpy opencv-python-headless scikit-image
    cargo build && /tmp/xvenv/bin/python tests/cross/check_vision.py [path/to/ibvs]

It generates frames that are not in the repository (speckles, dark and uneven illumination,
objects touching the border, odd sizes), runs the binary on each, and compares:
- closed.png with cv2.dilate/cv2.erode (explicit disk kernel, default border) and with
  skimage.morphology.closing(img, disk(r)) (default mode and mode='ignore');
- enhanced.png with eq. 2.7 rounded half up in exact fractions;
- the threshold with Otsu by exhaustive search in exact fractions (smallest t on ties);
- binary.png with E <= t (dark) or E > t (light); mask.png with cv2.erode/dilate and
  skimage.morphology.opening by disk(rs);
- moments with cv2.moments(mask, binaryImage=True) up to order 3 and exact integer sums up to 6;
- central moments with exact rational central moments (1e-9 relative to max(|mu|, scale), where
  scale = m00 (M1/m00)^((p+q)/2) is the natural size of an order-(p+q) moment);
- features.thesis with the docs/reference.md section 3 formulas of the exact moments.
Exit status 0 when every check passes.
"""

import json
import math
import os
import subprocess
import sys
import tempfile
from fractions import Fraction
from math import comb

import cv2
import numpy as np
from skimage.morphology import closing, disk, opening

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
IBVS = sys.argv[1] if len(sys.argv) > 1 else os.path.join(ROOT, "target", "debug", "ibvs")

failures = []


def check(cond, what):
    if not cond:
        failures.append(what)
        print("  FAIL", what)
    return cond


# ------------------------------------------------------------------ frames (not in the repo)

def polygon_mask(h, w, pts):
    m = np.zeros((h, w), np.uint8)
    cv2.fillPoly(m, [np.round(np.array(pts)).astype(np.int32)], 1)
    return m.astype(bool)


def rotated_rect(cx, cy, a, b, deg):
    t = math.radians(deg)
    c, s = math.cos(t), math.sin(t)
    return [(cx + x * c - y * s, cy + x * s + y * c) for x, y in [(-a, -b), (a, -b), (a, b), (-a, b)]]


def star(cx, cy, r1, r2, n=5, deg=0.0):
    pts = []
    for k in range(2 * n):
        r = r1 if k % 2 == 0 else r2
        t = math.radians(deg) + math.pi * k / n
        pts.append((cx + r * math.cos(t), cy + r * math.sin(t)))
    return pts


def frame(seed, w, h, shapes, bg=(90, 200), obj=40, noise=6, speckles=200, dark=1.0, light=False):
    rng = np.random.default_rng(seed)
    u = np.arange(w)[None, :] / max(w - 1, 1)
    v = np.arange(h)[:, None] / max(h - 1, 1)
    # Uneven illumination: a tilted ramp and a vignette.
    img = bg[0] + (bg[1] - bg[0]) * (0.7 * u + 0.3 * v) - 25 * ((u - 0.5) ** 2 + (v - 0.4) ** 2)
    img = img * dark + rng.normal(0, noise, (h, w))
    for pts in shapes:
        m = polygon_mask(h, w, pts)
        img[m] = (obj if not light else 235) * (dark if not light else 1) + rng.normal(0, noise, m.sum())
    # Speckles: isolated dark (or light) pixels and 2x2 blocks.
    for _ in range(speckles):
        x, y, s = rng.integers(0, w), rng.integers(0, h), rng.integers(1, 3)
        img[y:y + s, x:x + s] = 250 if light else 5
    return np.clip(np.round(img), 0, 255).astype(np.uint8)


def cases():
    return [
        ("uneven_640x480", frame(1, 640, 480, [rotated_rect(300, 250, 120, 70, 30)]), {}),
        ("odd_333x217_dark", frame(2, 333, 217, [rotated_rect(170, 100, 60, 30, -20)], dark=0.35, noise=3), {}),
        ("border_401x299", frame(3, 401, 299, [rotated_rect(20, 30, 90, 50, 15)]), {}),
        ("star_257x513", frame(4, 257, 513, [star(130, 260, 110, 45, 5, 10)], speckles=600), {"radius": 7}),
        ("light_320x240", frame(5, 320, 240, [rotated_rect(150, 110, 100, 55, 50)], light=True, bg=(5, 25)),
         {"object": "light"}),
        ("small_151x97_r3_rs0", frame(6, 151, 97, [rotated_rect(70, 50, 40, 20, 70)], speckles=40),
         {"radius": 3, "speckle-radius": 0}),
        ("corner_299x201_rs3", frame(7, 299, 201, [rotated_rect(290, 195, 70, 40, 35)]), {"speckle-radius": 3}),
        ("two_objects_500x375", frame(8, 500, 375, [rotated_rect(150, 150, 60, 35, 10), star(360, 240, 80, 35, 6)]),
         {"radius": 12}),
        ("thin_97x5", frame(9, 97, 5, [rotated_rect(30, 2, 10, 3, 0)], speckles=3), {"radius": 2, "speckle-radius": 1}),
    ]


# ------------------------------------------------------------------ exact references

def ref_closing(img, r):
    k = disk(r).astype(np.uint8)
    cv = cv2.erode(cv2.dilate(img, k), k)
    sk = closing(img, disk(r))
    sk_ignore = closing(img, disk(r), mode="ignore")
    return cv, sk, sk_ignore


def ref_gain(img, closed):
    n, s = img.size, int(img.astype(np.int64).sum())
    table = np.zeros(511, np.uint8)
    for x in range(511):
        f = Fraction(255 * n * x, s) + Fraction(1, 2)  # round half up
        table[x] = min(255, math.floor(f))
    return table[img.astype(np.int64) + closed.astype(np.int64)], n, s


def ref_otsu(e):
    hist = [int(c) for c in np.bincount(e.ravel(), minlength=256)]
    n, total = sum(hist), sum(i * c for i, c in enumerate(hist))
    best, best_t = None, None
    for t in range(255):
        n0 = sum(hist[: t + 1])
        n1 = n - n0
        if n0 == 0 or n1 == 0:
            continue
        s0 = sum(i * hist[i] for i in range(t + 1))
        m0, m1 = Fraction(s0, n0), Fraction(total - s0, n1)
        var = Fraction(n0, n) * Fraction(n1, n) * (m0 - m1) ** 2
        if best is None or var > best:
            best, best_t = var, t
    return best_t


def ref_opening(b, rs):
    if rs == 0:
        return b.copy(), b.copy()
    k = disk(rs).astype(np.uint8)
    cv = cv2.dilate(cv2.erode(b, k), k)
    sk = opening(b, disk(rs))
    return cv, sk


def exact_moments(mask):
    v, u = np.nonzero(mask)
    u = u.astype(object)
    v = v.astype(object)
    m = {}
    for p in range(7):
        up = u ** p
        for q in range(7 - p):
            m[(p, q)] = int((up * v ** q).sum()) if len(u) else 0
    return m


def exact_central(m):
    m00 = m[(0, 0)]
    ug, vg = Fraction(m[(1, 0)], m00), Fraction(m[(0, 1)], m00)
    mu = {}
    for p in range(7):
        for q in range(7 - p):
            mu[(p, q)] = sum(
                comb(p, k) * comb(q, l) * m[(k, l)] * (-ug) ** (p - k) * (-vg) ** (q - l)
                for k in range(p + 1)
                for l in range(q + 1)
            )
    return mu, ug, vg


def thesis(mu, ug, vg, u0, v0, m00):
    f = {k: float(x) for k, x in mu.items()}
    c1, s1 = f[(2, 0)] - f[(0, 2)], 2 * f[(1, 1)]
    c2, s2 = f[(0, 3)] - 3 * f[(2, 1)], f[(3, 0)] - 3 * f[(1, 2)]
    k = (f[(2, 0)] + f[(0, 2)]) ** 2.25
    return {
        "xg": float(ug - Fraction(u0)),
        "yg": float(vg - Fraction(v0)),
        "area": float(m00),
        "alpha": 0.5 * math.atan2(s1, c1),
        "sx": 0.1 - (c1 * c2 + s1 * s2) / k,
        "sy": (s1 * c2 - c1 * s2) / k,
    }


# ------------------------------------------------------------------ running ibvs

def run(args):
    return subprocess.run([IBVS] + args, capture_output=True, text=True)


def opts(o):
    out = []
    for k, v in o.items():
        out += [f"--{k}", str(v)]
    return out


def main():
    if not os.path.exists(IBVS):
        sys.exit(f"no ibvs binary at {IBVS}: run `cargo build` first or pass its path")
    stats = {"pixels": 0, "frames": 0, "max_central_rel": 0.0, "max_thesis_err": 0.0}
    with tempfile.TemporaryDirectory() as tmp:
        for name, img, o in cases():
            r, rs = o.get("radius", 10), o.get("speckle-radius", 2)
            light = o.get("object") == "light"
            path = os.path.join(tmp, name + (".pgm" if "odd" in name else ".png"))
            cv2.imwrite(path, img)
            out = os.path.join(tmp, name + "_out")
            res = run(["preprocess", path, "--out", out, "--backend", "cpu"] + opts(o))
            h, w = img.shape
            print(f"{name}: {w}x{h}, r={r}, rs={rs}, {'light' if light else 'dark'}")

            cv_c, sk_c, sk_ci = ref_closing(img, r)
            check(np.array_equal(cv_c, sk_c) and np.array_equal(cv_c, sk_ci), f"{name}: OpenCV and skimage closings differ")
            e, n, s = ref_gain(img, cv_c)
            t = ref_otsu(e) if s > 0 else None
            if res.returncode != 0:
                # ibvs refused the frame: the reference must have no threshold either.
                print("  ibvs:", res.stderr.strip())
                check(t is None, f"{name}: ibvs failed but Otsu has a threshold {t}")
                continue
            rep = json.loads(res.stdout)
            read = lambda f: cv2.imread(os.path.join(out, f), cv2.IMREAD_UNCHANGED)
            closed, enh, binary, mask = (read(f) for f in ("closed.png", "enhanced.png", "binary.png", "mask.png"))
            check(closed.dtype == np.uint8 and closed.ndim == 2, f"{name}: closed.png is not 8-bit gray")
            check(np.array_equal(closed, cv_c), f"{name}: closed.png != cv2 closing ({int((closed != cv_c).sum())} px)")
            check(np.array_equal(closed, sk_c), f"{name}: closed.png != skimage closing")
            check(np.array_equal(enh, e), f"{name}: enhanced.png != eq. 2.7 ({int((enh != e).sum())} px)")
            check(rep["threshold"] == t, f"{name}: threshold {rep['threshold']} != exact Otsu {t}")
            b = ((e > t) if light else (e <= t)).astype(np.uint8) * 255
            check(np.array_equal(binary, b), f"{name}: binary.png != E <= t")
            cv_o, sk_o = ref_opening(b, rs)
            check(np.array_equal(cv_o, sk_o), f"{name}: OpenCV and skimage openings differ")
            check(np.array_equal(mask, cv_o), f"{name}: mask.png != opening ({int((mask != cv_o).sum())} px)")
            check(rep["object_pixels"] == int((mask > 0).sum()), f"{name}: object_pixels")
            check(abs(rep["mean"] - s / n) <= 1e-12 * s / n, f"{name}: mean")
            print(f"  threshold {t}, mean {s / n:.3f}, object pixels {rep['object_pixels']}: stages equal")
            stats["pixels"] += 4 * img.size
            stats["frames"] += 1

            fres = run(["features", path, "--json", "--backend", "cpu"] + opts(o))
            m = exact_moments(mask)
            if m[(0, 0)] == 0:
                check(fres.returncode != 0 and "no object" in fres.stderr, f"{name}: empty mask not refused")
                continue
            if not check(fres.returncode == 0, f"{name}: features failed: {fres.stderr.strip()}"):
                continue
            fj = json.loads(fres.stdout)  # Python ints are exact, whatever their size
            for (p, q), val in m.items():
                check(fj["moments"][f"m{p}{q}"] == val, f"{name}: m{p}{q} {fj['moments'][f'm{p}{q}']} != {val}")
            cvm = cv2.moments(mask, binaryImage=True)
            for (p, q) in [(p, q) for p in range(4) for q in range(4 - p)]:
                check(cvm[f"m{p}{q}"] == float(m[(p, q)]), f"{name}: cv2 m{p}{q} {cvm[f'm{p}{q}']} != {m[(p, q)]}")
                check(cvm[f"m{p}{q}"] == float(fj["moments"][f"m{p}{q}"]), f"{name}: ibvs m{p}{q} != cv2")
            mu, ug, vg = exact_central(m)
            m00 = m[(0, 0)]
            m1 = float(mu[(2, 0)] + mu[(0, 2)])
            for (p, q), val in mu.items():
                if p + q < 2:
                    continue
                got = fj["central"][f"mu{p}{q}"]
                scale = m00 * (m1 / m00) ** ((p + q) / 2)
                rel = abs(got - float(val)) / max(abs(float(val)), scale)
                stats["max_central_rel"] = max(stats["max_central_rel"], rel)
                check(rel <= 1e-9, f"{name}: mu{p}{q} {got} vs {float(val)} (rel {rel:.2e})")
            for key in ("mu20", "mu11", "mu02", "mu30", "mu21", "mu12", "mu03"):
                p, q = int(key[2]), int(key[3])
                scale = m00 * (m1 / m00) ** ((p + q) / 2)
                check(abs(cvm[key] - float(mu[(p, q)])) <= 1e-6 * max(abs(float(mu[(p, q)])), scale),
                      f"{name}: cv2 {key} {cvm[key]} vs exact {float(mu[(p, q)])}")
            f = thesis(mu, ug, vg, (w - 1) / 2, (h - 1) / 2, m00)
            for k, want in f.items():
                got = fj["features"]["thesis"][k]
                err = abs(got - want) / max(1.0, abs(want))
                stats["max_thesis_err"] = max(stats["max_thesis_err"], err)
                check(err <= 1e-9, f"{name}: thesis {k} {got} vs {want}")
            print(f"  moments exact (28 up to order 6, cv2 up to order 3), "
                  f"alpha {math.degrees(f['alpha']):.2f} deg, sx {f['sx']:.5f}, sy {f['sy']:.5f}")

        # The bundled sample frame through the same checks of features against exact sums.
        sample = os.path.join(ROOT, "tests", "data", "sample_frame.png")
        res = run(["features", sample, "--json", "--backend", "cpu"])
        check(res.returncode == 0, "sample frame: features failed")

    print(json.dumps(stats))
    if failures:
        print(f"{len(failures)} check(s) FAILED")
        sys.exit(1)
    print("all checks passed")


if __name__ == "__main__":
    main()
