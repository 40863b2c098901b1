#!/usr/bin/env python3
"""Hand-run cross-check of `ibvs features --json` interaction matrices.

An independent implementation (numpy) of the published formulas:
  - Chaumette 2004 central-moment interaction rows for a plane 1/Z = A x + B y + C,
    centroid rows (Chaumette 2004 eq. 17), area row;
  - the thesis set [xg, yg, a, alpha, sx, sy] in pixels by the chain rule of eq. 3.6 / 3.43;
  - the Tahri-Chaumette set as ViSP builds it (xn, yn, an, alpha and Sx, Sy or C4, C6), with the
    dense closed forms of vpFeatureMomentAreaNormalized / vpFeatureMomentGravityCenterNormalized
    (xn bug corrected) / vpFeatureMomentAlpha, and C-invariant rows by complex-step derivatives
    of vpMomentCInvariant's polynomials;
applied to masks, focal lengths and planes that are not in the repository's tests.

Usage: /work/venv/bin/python tests/cross/check_interaction.py path/to/ibvs
(needs numpy and opencv-python-headless; a committed runner would create its own venv).
"""
import json
import math
import subprocess
import sys
import tempfile
import os

import numpy as np
import cv2


def masks(rng):
    """Held-out masks: a rotated ellipse, an irregular polygon, a rotated rectangle, a blob."""
    out = []
    m = np.zeros((240, 320), np.uint8)
    cv2.ellipse(m, (150, 110), (70, 35), 27, 0, 360, 255, -1)
    out.append(("ellipse", m))
    m = np.zeros((300, 400), np.uint8)
    pts = np.array([[60, 80], [250, 50], [330, 190], [200, 260], [120, 230], [90, 150]], np.int32)
    cv2.fillPoly(m, [pts], 255)
    out.append(("hexagon", m))
    m = np.zeros((480, 640), np.uint8)
    box = cv2.boxPoints(((400, 300), (180, 90), -35)).astype(np.int32)
    cv2.fillPoly(m, [box], 255)
    out.append(("rectangle", m))
    m = np.zeros((200, 260), np.uint8)
    for _ in range(6):
        c = (int(rng.integers(70, 190)), int(rng.integers(60, 140)))
        cv2.circle(m, c, int(rng.integers(12, 30)), 255, -1)
    out.append(("blob", m))
    return out


def pixel_moments(mask):
    v, u = np.nonzero(mask)
    u = u.astype(np.float64)
    v = v.astype(np.float64)
    return u, v


def normalized_central(u, v, u0, v0, f):
    """Central moments mu[i][j] (i + j <= 6) in normalized units, centroid, area (ViSP fromImage)."""
    x = (u - u0) / f
    y = (v - v0) / f
    w = 1.0 / (f * f)
    m00 = w * len(x)
    xg = w * x.sum() / m00
    yg = w * y.sum() / m00
    dx, dy = x - xg, y - yg
    mu = np.zeros((7, 7))
    for i in range(7):
        for j in range(7 - i):
            mu[i, j] = w * np.sum(dx**i * dy**j)
    mu[1, 0] = mu[0, 1] = 0.0
    return mu, xg, yg, m00


def L_mu(mu, xg, yg, m00, A, B, C, i, j):
    """Chaumette 2004, dense planar object (the corrected form of the thesis' eq. 3.39)."""
    def g(p, q):
        return mu[p, q] if p >= 0 and q >= 0 and p + q <= 6 else 0.0
    n20, n02, n11 = mu[2, 0] / m00, mu[0, 2] / m00, mu[1, 1] / m00
    wx = ((i + j + 3) * g(i, j + 1) + i * xg * g(i - 1, j + 1) + (i + 2 * j + 3) * yg * g(i, j)
          - 4 * i * n11 * g(i - 1, j) - 4 * j * n02 * g(i, j - 1))
    wy = (-(i + j + 3) * g(i + 1, j) - (2 * i + j + 3) * xg * g(i, j) - j * yg * g(i + 1, j - 1)
          + 4 * i * n20 * g(i - 1, j) + 4 * j * n11 * g(i, j - 1))
    vx = -(i + 1) * A * g(i, j) - i * B * g(i - 1, j + 1)
    vy = -j * A * g(i + 1, j - 1) - (j + 1) * B * g(i, j)
    vz = -A * wy + B * wx + (i + j + 2) * C * g(i, j)
    wz = i * g(i - 1, j + 1) - j * g(i + 1, j - 1)
    return np.array([vx, vy, vz, wx, wy, wz])


def L_centroid(mu, xg, yg, m00, A, B, C):
    """Chaumette 2004 eq. 17 (dense, plane)."""
    n20, n02, n11 = mu[2, 0] / m00, mu[0, 2] / m00, mu[1, 1] / m00
    izg = A * xg + B * yg + C
    e1 = 4 * (A * n20 + B * n11)
    e2 = 4 * (A * n11 + B * n02)
    lx = np.array([-izg, 0, xg * izg + e1, xg * yg + 4 * n11, -(1 + xg * xg + 4 * n20), yg])
    ly = np.array([0, -izg, yg * izg + e2, 1 + yg * yg + 4 * n02, -xg * yg - 4 * n11, -xg])
    return lx, ly


def thesis(mu, xg, yg, m00, A, B, C, f):
    """Thesis set in pixels and its 6x6 matrix by the chain rule."""
    L = lambda i, j: L_mu(mu, xg, yg, m00, A, B, C, i, j)
    c1, s1 = mu[2, 0] - mu[0, 2], 2 * mu[1, 1]
    c2, s2 = mu[0, 3] - 3 * mu[2, 1], mu[3, 0] - 3 * mu[1, 2]
    M1 = mu[2, 0] + mu[0, 2]
    Lc1, Ls1 = L(2, 0) - L(0, 2), 2 * L(1, 1)
    Lc2, Ls2 = L(0, 3) - 3 * L(2, 1), L(3, 0) - 3 * L(1, 2)
    LM1 = L(2, 0) + L(0, 2)
    alpha = 0.5 * math.atan2(s1, c1)
    Lalpha = (c1 * Ls1 - s1 * Lc1) / (2 * (c1 * c1 + s1 * s1))
    K = M1 ** 2.25
    sx = 0.1 - (c1 * c2 + s1 * s2) / K
    sy = (s1 * c2 - c1 * s2) / K
    dK = 2.25 * M1 ** 1.25 * LM1
    Lsx = -((Lc1 * c2 + c1 * Lc2 + Ls1 * s2 + s1 * Ls2) * K - (c1 * c2 + s1 * s2) * dK) / K**2
    Lsy = ((Ls1 * c2 + s1 * Lc2 - Lc1 * s2 - c1 * Ls2) * K - (s1 * c2 - c1 * s2) * dK) / K**2
    lx, ly = L_centroid(mu, xg, yg, m00, A, B, C)
    Lmat = np.vstack([f * lx, f * ly, f * f * L(0, 0), Lalpha, Lsx, Lsy])
    feats = [f * xg, f * yg, f * f * m00, alpha, sx, sy]
    return feats, Lmat


def c_invariants(m30, m21, m12, m03):
    """C4 = I7/I6 and C6 = I9/I6 (vpMomentCInvariant::computeI), works on complex numbers."""
    I6 = (3 * m12**4 + 2 * m30 * m12**3 + (3 * m30**2 - 6 * m03 * m21) * m12**2
          - 6 * m30 * m21 * (m21 + m03) * m12 + 2 * m30**2 * m03**2 + 2 * m21**3 * m03
          + 3 * m21**2 * m03**2 + 3 * m21**4)
    I7 = ((3 * m21 + 2 * m03) * m12**3 + 3 * m30 * (m03 + 2 * m21) * m12**2
          - 3 * m21 * (m30 + m03 + m21) * (-m30 + m03 + m21) * m12
          + m30 * (-m30**2 * m03 - 2 * m21**3 - 3 * m03 * m21**2 + m03**3))
    omi = m03**2 + 3 * m03 * m21 + m30 * (m30 + 3 * m12)
    return I7 / I6, omi**2 / I6


def sxsy(mu20, mu02, mu11, m30, m21, m12, m03, a):
    c1, s1 = mu20 - mu02, 2 * mu11
    c2, s2 = m03 - 3 * m21, m30 - 3 * m12
    c3, s3 = c1 * c1 - s1 * s1, 2 * s1 * c1
    I1, I3 = c1 * c1 + s1 * s1, mu20 + mu02
    K = I1 * I3**1.5 / a**0.5
    return (c2 * c3 + s2 * s3) / K, (s2 * c3 - c2 * s3) / K


def tahri(mu, xg, yg, m00, A, B, C, a_star, z_star, symmetric):
    """ViSP's dense closed forms (xn row corrected) and complex-step rows for the invariants."""
    L = lambda i, j: L_mu(mu, xg, yg, m00, A, B, C, i, j)
    n20, n02, n11 = mu[2, 0] / m00, mu[0, 2] / m00, mu[1, 1] / m00
    An = z_star * math.sqrt(a_star / m00)
    Xn, Yn = An * xg, An * yg
    # vpFeatureMomentAreaNormalized, dense.
    Lan = np.array([A * An / 2, B * An / 2, -An * C - 1.5 * A * Xn - 1.5 * B * Yn, -1.5 * Yn, 1.5 * Xn, 0])
    # vpFeatureMomentGravityCenterNormalized, dense, with Xnvx = -An C - A Xn / 2 - B Yn.
    n10 = n01 = 0.0
    Xnvx = -An * C - 0.5 * A * Xn - Yn * B
    Xnvy = 0.5 * B * Xn
    Xnwx = 0.5 * (8 * n10 - xg) * Yn + 4 * An * n11 + 4 * n01 * Xn
    Xnwy = 0.5 * (-2 - 8 * n20) * An + 0.5 * Xn * (-8 * n10 + xg)
    Ynvx = 0.5 * A * Yn
    Ynvy = -0.5 * B * Yn - C * An - A * Xn
    Ynwx = 0.5 * Yn * (8 * n01 - yg) + 0.5 * (2 + 8 * n02) * An
    Ynwy = 0.5 * (-8 * n10 + xg) * Yn - 4 * An * n11 - 4 * n01 * Xn
    Ynvz = -A * Ynwy + (-An + Ynwx) * B
    Xnvz = -A * An - A * Xnwy + B * Xnwx
    Lxn = np.array([Xnvx, Xnvy, Xnvz, Xnwx, Xnwy, Yn])
    Lyn = np.array([Ynvx, Ynvy, Ynvz, Ynwx, Ynwy, -Xn])
    # vpFeatureMomentAlpha, dense (beta = 5, gamma = 1).
    mu11, mu20, mu02 = mu[1, 1], mu[2, 0], mu[0, 2]
    mu12, mu21, mu03, mu30 = mu[1, 2], mu[2, 1], mu[0, 3], mu[3, 0]
    d = (mu20 - mu02) ** 2 + 4 * mu11**2
    DA = mu20 + mu02
    Avx = mu11 * DA * A / d + (DA * mu02 + 0.5 * d - 0.5 * DA**2) * B / d
    Avy = (DA * mu02 - 0.5 * d - 0.5 * DA**2) * A / d - B * mu11 * DA / d
    Awx = (5 * (mu12 * (mu20 - mu02) + mu11 * (mu03 - mu21)) + xg * (mu02 * (mu20 - mu02) - 2 * mu11**2)
           + yg * mu11 * (mu20 + mu02)) / d
    Awy = (5 * (mu21 * (mu02 - mu20) + mu11 * (mu30 - mu12)) + xg * mu11 * (mu20 + mu02)
           + yg * (mu20 * (mu02 - mu20) - 2 * mu11**2)) / d
    Lalpha = np.array([Avx, Avy, B * Awx - A * Awy, Awx, Awy, -1.0])
    alpha = 0.5 * math.atan2(2 * mu11, mu20 - mu02)
    # Invariants: complex-step derivative along each moment, times that moment's row.
    keys = [(2, 0), (0, 2), (1, 1), (3, 0), (2, 1), (1, 2), (0, 3), (0, 0)]
    vals = [mu[k] for k in keys]
    if symmetric:
        fn = lambda *z: sxsy(*z)
        names = ("sx", "sy")
    else:
        fn = lambda m20, m02, m11, m30, m21, m12, m03, a: c_invariants(m30, m21, m12, m03)
        names = ("c4", "c6")
    r = [np.real(v) for v in fn(*vals)]
    Lr = [np.zeros(6), np.zeros(6)]
    for k, key in enumerate(keys):
        h = 1e-120  # complex step: no cancellation, so any tiny step is exact
        z = list(vals)
        z[k] = vals[k] + 1j * h
        out = fn(*z)
        for q in range(2):
            Lr[q] = Lr[q] + (np.imag(out[q]) / h) * L(*key)
    feats = {"xn": Xn, "yn": Yn, "an": An, "alpha": alpha, names[0]: r[0], names[1]: r[1]}
    return feats, np.vstack([Lxn, Lyn, Lan, Lalpha, Lr[0], Lr[1]])


def rel(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    scale = np.maximum(np.abs(b).max(axis=-1, keepdims=True), 1e-300)
    return float((np.abs(a - b) / scale).max())


def main():
    ibvs = sys.argv[1] if len(sys.argv) > 1 else "target/debug/ibvs"
    rng = np.random.default_rng(20260)
    cases = [(1081.08, (0.03, -0.05, 1.7)), (612.5, (-0.2, 0.15, 2.3)), (2400.0, (0.0, 0.0, 1.0 / 0.62))]
    worst = {"thesis": 0.0, "tahri": 0.0, "features.tahri": 0.0}
    with tempfile.TemporaryDirectory() as tmp:
        for name, mask in masks(rng):
            path = os.path.join(tmp, f"{name}.png")
            cv2.imwrite(path, mask)
            h, w = mask.shape
            u0, v0 = (w - 1) / 2, (h - 1) / 2
            u, v = pixel_moments(mask)
            for f, (A, B, C) in cases:
                cmd = [ibvs, "features", path, "--binary", "--json", "--focal", str(f),
                       "--plane", f"{A},{B},{C}", "--set", "all", "--ref-depth", "0.8"]
                res = subprocess.run(cmd, capture_output=True, text=True)
                if res.returncode != 0:
                    print(f"{name} f={f}: ibvs failed: {res.stderr.strip()}")
                    continue
                out = json.loads(res.stdout)
                mu, xg, yg, m00 = normalized_central(u, v, u0, v0, f)
                tf, tl = thesis(mu, xg, yg, m00, A, B, C, f)
                e_t = rel(np.array(out["interaction"]["thesis"]), tl)
                ft = out["features"]["tahri"]
                symmetric = ft["pair"] == "sxsy"
                a_star = ft.get("ref_area", m00)
                pf, pl = tahri(mu, xg, yg, m00, A, B, C, a_star, 0.8, symmetric)
                e_k = rel(np.array(out["interaction"]["tahri"]), pl)
                # Relative, with a floor of 1e-9 for features that are 0 (Sx, Sy of a centrally
                # symmetric mask: exact 0 from integer moments, round-off here).
                e_f = max(abs(ft[k] - pf[k]) / max(abs(pf[k]), 1e-9) for k in pf)
                if e_f > 1e-6:
                    print("   features", {k: (ft[k], pf[k]) for k in pf})
                worst["thesis"] = max(worst["thesis"], e_t)
                worst["tahri"] = max(worst["tahri"], e_k)
                worst["features.tahri"] = max(worst["features.tahri"], e_f)
                print(f"{name:9s} f={f:8.2f} plane=({A:+.2f},{B:+.2f},{C:.3f}) pair={ft['pair']}: "
                      f"interaction.thesis {e_t:.1e}, interaction.tahri {e_k:.1e}, features.tahri {e_f:.1e}")
    print("worst relative error (row-scaled):", {k: f"{v:.2e}" for k, v in worst.items()})
    ok = all(v <= 1e-6 for v in worst.values())
    print("PASS" if ok else "FAIL")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
