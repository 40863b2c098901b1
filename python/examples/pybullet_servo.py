#!/usr/bin/env python3
"""The ibvs servo driven by an independent simulator: PyBullet's own kinematics and renderer.

The robot of a scenario (its URDF) is loaded into PyBullet (`p.DIRECT`, the CPU renderer
`ER_TINY_RENDERER`, which needs no OpenGL); the camera sits at the `camera_optical_frame`
link, placed by PyBullet's forward kinematics; the scene is the scenario's (the table's and the
target's gray levels, the target's outline and pose). The servo (`ibvs.Servo.from_scenario`)
is taught on the frame PyBullet renders at the taught joints, then steps from the initial
joints, and its joint rates are integrated (`q += qdot * dt`) in PyBullet. It prints the
iterations, the stop cause and the final camera pose error measured with PyBullet's
kinematics.

Pixels: ibvs puts pixel (i, j)'s centre at image coordinates (i, j), so the pinhole model is
u = f X/Z + u0 with u0 = (W-1)/2 for a centred camera. PyBullet's TinyRenderer samples each
pixel at its corner, not at its centre as OpenGL does, so the usual symmetric projection
matrix (`computeProjectionMatrixFOV`) draws everything half a pixel off; `projection_matrix`
corrects it, and `check_pixels` measures it on every run.

    python python/examples/pybullet_servo.py                 # tasks 1-4
    python python/examples/pybullet_servo.py task1 --backend cpu
"""

import argparse
import math
import os
import sys
import tempfile
import time

import numpy as np
import pybullet as p

import ibvs

NEAR, FAR = 0.01, 10.0

# Where, inside a pixel, the renderer samples the scene (0.5: the centre, as OpenGL; 0: the
# corner). Measured by `check_pixels`: TinyRenderer samples at the corner.
SAMPLE = 0.0


def projection_matrix(f, u0, v0, w, h, sample=SAMPLE):
    """The OpenGL projection (column-major, as PyBullet takes it) of a pinhole camera with
    focal length f and principal point (u0, v0) in pixels, for a renderer that samples pixel
    (i, j) (j counted from the top) at (i + sample, j + sample)."""
    P = np.zeros((4, 4))
    P[0, 0] = 2 * f / w
    P[0, 2] = 1 - 2 * (u0 + sample) / w
    P[1, 1] = 2 * f / h
    P[1, 2] = 2 * (v0 + 1 - sample) / h - 1
    P[2, 2] = -(FAR + NEAR) / (FAR - NEAR)
    P[2, 3] = -2 * FAR * NEAR / (FAR - NEAR)
    P[3, 2] = -1
    return P.T.flatten().tolist()


def view_matrix(T):
    """The OpenGL view matrix (column-major) of a camera whose optical frame (x right, y down,
    z forward) is the 4x4 pose T in the world; OpenGL looks along -z with y up."""
    R = T[:3, :3] @ np.diag([1.0, -1.0, -1.0])
    V = np.eye(4)
    V[:3, :3] = R.T
    V[:3, 3] = -R.T @ T[:3, 3]
    return V.T.flatten().tolist()


class quiet:
    """Silences the C library's stdout and stderr inside the block."""

    def __enter__(self):
        sys.stdout.flush()
        sys.stderr.flush()
        self.saved = [os.dup(1), os.dup(2)]
        null = os.open(os.devnull, os.O_WRONLY)
        os.dup2(null, 1)
        os.dup2(null, 2)
        os.close(null)

    def __exit__(self, *exc):
        for fd, saved in zip((1, 2), self.saved):
            os.dup2(saved, fd)
            os.close(saved)


class World:
    """A scenario's robot and scene in PyBullet."""

    def __init__(self, sc, sample=SAMPLE):
        self.sc = sc
        self.sample = sample
        self.client = p.connect(p.DIRECT)
        with tempfile.NamedTemporaryFile("w", suffix=".urdf", delete=False) as f:
            f.write(sc.urdf)
        try:
            with quiet():  # its importer prints a warning per link without inertia
                self.body = p.loadURDF(f.name, useFixedBase=True, physicsClientId=self.client)
        finally:
            os.unlink(f.name)
        joints, links = {}, {}
        for k in range(p.getNumJoints(self.body, physicsClientId=self.client)):
            info = p.getJointInfo(self.body, k, physicsClientId=self.client)
            joints[info[1].decode()] = k
            links[info[12].decode()] = k
        robot = sc.robot
        self.joints = [joints[n] for n in robot.joint_names]
        self.camera_link = links[robot.tip]
        self.width, self.height = sc.image_size
        self.focal, (self.u0, self.v0) = sc.focal, sc.principal
        self.projection = projection_matrix(self.focal, self.u0, self.v0, self.width,
                                            self.height, sample)
        # The table: a large flat box under the target; the target: its outline as a flat
        # mesh (a fan from its centre, both faces), in world coordinates.
        outline = sc.target_outline
        gray = lambda g: [g / 255.0] * 3 + [1.0]
        table_z = min(0.0, outline[:, 2].min()) - 0.01
        table = p.createVisualShape(p.GEOM_BOX, halfExtents=[5, 5, 0.001],
                                    rgbaColor=gray(sc.background_gray),
                                    physicsClientId=self.client)
        p.createMultiBody(baseVisualShapeIndex=table, basePosition=[0, 0, table_z - 0.001],
                          physicsClientId=self.client)
        centre = sc.target_pose[:3, 3]
        vertices = [centre.tolist()] + outline.tolist()
        n = len(outline)
        indices = []
        for k in range(n):
            a, b = 1 + k, 1 + (k + 1) % n
            indices += [0, a, b, 0, b, a]
        target = p.createVisualShape(p.GEOM_MESH, vertices=vertices, indices=indices,
                                     rgbaColor=gray(sc.target_gray),
                                     physicsClientId=self.client)
        p.createMultiBody(baseVisualShapeIndex=target, physicsClientId=self.client)

    def close(self):
        p.disconnect(self.client)

    def set_joints(self, q):
        for k, v in zip(self.joints, q):
            p.resetJointState(self.body, k, float(v), physicsClientId=self.client)

    def camera_pose(self):
        """The camera's pose in the world by PyBullet's forward kinematics (4x4)."""
        s = p.getLinkState(self.body, self.camera_link, computeForwardKinematics=True,
                           physicsClientId=self.client)
        T = np.eye(4)
        T[:3, :3] = np.array(p.getMatrixFromQuaternion(s[5])).reshape(3, 3)
        T[:3, 3] = s[4]
        return T

    def render(self, projection=None):
        """The gray frame (H x W uint8) PyBullet renders at the current joints."""
        _, _, rgba, _, _ = p.getCameraImage(
            self.width, self.height, view_matrix(self.camera_pose()),
            projection or self.projection, renderer=p.ER_TINY_RENDERER, shadow=0,
            lightAmbientCoeff=1.0, lightDiffuseCoeff=0.0, lightSpecularCoeff=0.0,
            flags=p.ER_NO_SEGMENTATION_MASK, physicsClientId=self.client)
        rgba = np.asarray(rgba, np.uint8).reshape(self.height, self.width, 4)
        return np.ascontiguousarray(rgba[:, :, 0])

    def pinhole(self, points):
        """World points projected by the pinhole model at the current camera pose (N x 2)."""
        T = self.camera_pose()
        c = (points - T[:3, 3]) @ T[:3, :3]
        return np.stack([self.focal * c[:, 0] / c[:, 2] + self.u0,
                         self.focal * c[:, 1] / c[:, 2] + self.v0], axis=1)


def polygon_centroid(pts):
    """Area and centroid of a polygon (shoelace)."""
    x, y = pts[:, 0], pts[:, 1]
    xs, ys = np.roll(x, -1), np.roll(y, -1)
    cross = x * ys - xs * y
    a = cross.sum() / 2
    return abs(a), np.array([((x + xs) * cross).sum(), ((y + ys) * cross).sum()]) / (6 * a)


def check_pixels(world, q):
    """The offset (px) between the rendered target's mask centroid and the pinhole model's
    (the projected outline's centroid) at joints q, with this world's projection and with
    the plain symmetric one. The corners land where the pinhole model puts them when the
    first is a small fraction of a pixel."""
    world.set_joints(q)
    _, want = polygon_centroid(world.pinhole(world.sc.target_outline))
    mid = (int(world.sc.target_gray) + int(world.sc.background_gray)) / 2
    out = []
    symmetric = p.computeProjectionMatrixFOV(
        math.degrees(2 * math.atan(world.height / 2 / world.focal)),
        world.width / world.height, NEAR, FAR)
    for proj in (world.projection, symmetric):
        mask = world.render(proj) < mid if world.sc.target_gray < mid else None
        if mask is None:
            mask = world.render(proj) > mid
        v, u = np.nonzero(mask)
        out.append(np.array([u.mean(), v.mean()]) - want)
    return out


def pose_error(T, taught):
    """Translation (m) and rotation (deg) between two camera poses."""
    d = np.linalg.norm(T[:3, 3] - taught[:3, 3])
    r = taught[:3, :3].T @ T[:3, :3]
    return d, math.degrees(math.acos(max(-1.0, min(1.0, (np.trace(r) - 1) / 2))))


def run(name, backend="cpu", verbose=True):
    """Teaches and servoes scenario `name` in PyBullet; returns what happened."""
    sc = ibvs.Scenario.load(name)
    world = World(sc)
    try:
        q_taught = np.array(sc.taught_joints)
        world.set_joints(q_taught)
        taught = world.camera_pose()
        fk_gap = np.abs(taught - sc.robot.fk(q_taught)).max()
        offset, plain = check_pixels(world, q_taught)
        servo = ibvs.Servo.from_scenario(sc, front_end=sc.front_end(backend))
        world.set_joints(q_taught)
        servo.teach(world.render(), q_taught)
        q = np.array(sc.initial_joints)
        t0 = time.perf_counter()
        tick = None
        for it in range(sc.max_iterations):
            world.set_joints(q)
            tick = servo.step(world.render(), q)
            if tick.stop is not None:
                break
            q = q + tick.qdot * sc.dt
        elapsed = time.perf_counter() - t0
        world.set_joints(q)
        final = world.camera_pose()
        # Every pose the target's rotational symmetry maps the taught one to sees its image.
        target = sc.target_pose
        n = sc.target_symmetry
        errors = []
        for k in range(n):
            c, s = math.cos(2 * math.pi * k / n), math.sin(2 * math.pi * k / n)
            turn = np.eye(4)
            turn[:2, :2] = [[c, -s], [s, c]]
            errors.append(pose_error(final, target @ turn @ np.linalg.inv(target) @ taught))
        d, r = min(errors, key=lambda e: e[1])
        cause = tick.stop.cause if tick.stop is not None else "iteration_cap"
        result = {
            "scenario": name,
            "iterations": it + 1 if tick.stop is None else tick.iteration + 1,
            "stop": cause,
            "detail": tick.stop.detail if tick.stop is not None else "",
            "translation_mm": 1000 * d,
            "rotation_deg": r,
            "fk_gap": fk_gap,
            "pixel_offset": offset,
            "pixel_offset_symmetric": plain,
            "seconds": elapsed,
        }
    finally:
        world.close()
    if verbose:
        ok = cause == "converged" and d < 0.005 and r < 1.0
        print(f"{name}: {result['iterations']} iterations, stop: {cause}; final pose error "
              f"{1000 * d:.2f} mm, {r:.3f} deg (PyBullet's kinematics) "
              f"{'within' if ok else 'NOT within'} 5 mm / 1 deg; {elapsed:.1f} s")
        print(f"  PyBullet's FK vs ibvs's at the taught joints: {fk_gap:.1e}; mask centroid "
              f"minus pinhole centroid: ({offset[0]:+.3f}, {offset[1]:+.3f}) px "
              f"(symmetric projection: ({plain[0]:+.3f}, {plain[1]:+.3f}) px)")
    return result


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scenarios", nargs="*", default=["task1", "task2", "task3", "task4"])
    ap.add_argument("--backend", default="cpu", choices=["auto", "cpu", "gpu", "reference"])
    args = ap.parse_args()
    bad = 0
    for name in args.scenarios:
        r = run(name, args.backend)
        bad += not (r["stop"] == "converged" and r["translation_mm"] < 5 and r["rotation_deg"] < 1)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
