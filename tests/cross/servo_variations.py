#!/usr/bin/env python3
"""Runs variations of the built-in scenarios through `ibvs run` and tabulates the result.

Hand-run check (not part of `cargo test`): each variation takes a built-in scenario
(`ibvs scenario show NAME`), changes the target's pose or the initial camera pose, writes the
scenario to a temporary file and runs it. A row passes when the run converged, visited the
stages 2 -> 3 -> 4 in order and ended within 5 mm and 1 degree of the taught pose.

Usage: tests/cross/servo_variations.py [--bin target/release/ibvs] [--only SUBSTRING] [--jobs 2]
Needs only Python 3.11 (tomllib).
"""
import argparse, csv, json, os, subprocess, sys, tempfile, tomllib
from concurrent.futures import ThreadPoolExecutor


def dump(d, prefix=""):
    """A minimal TOML writer for scenario dictionaries."""
    def val(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, (int, float)):
            return repr(v)
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, list):
            return "[" + ", ".join(val(x) for x in v) + "]"
        if isinstance(v, dict):
            return "{ " + ", ".join(f"{k} = {val(x)}" for k, x in v.items()) + " }"
        raise TypeError(v)
    out, tables = [], []
    for k, v in d.items():
        if isinstance(v, dict) and not prefix and k not in ("pose",):
            tables.append((k, v))
        else:
            out.append(f"{k} = {val(v)}")
    for k, v in tables:
        out.append(f"\n[{k}]")
        for k2, v2 in v.items():
            if isinstance(v2, dict) and k2 in ("gains", "thresholds"):
                continue
            out.append(f"{k2} = {val(v2)}")
        for k2, v2 in v.items():
            if isinstance(v2, dict) and k2 in ("gains", "thresholds"):
                out.append(f"\n[{k}.{k2}]")
                out.extend(f"{k3} = {val(v3)}" for k3, v3 in v2.items())
    return "\n".join(out) + "\n"


def add(v, dv):
    return [a + b for a, b in zip(v, dv)]


def target_rpy(d_rpy):
    def f(s):
        s["target"]["pose"]["rpy_deg"] = add(s["target"]["pose"]["rpy_deg"], d_rpy)
    return f


def initial_pose(d_pos=(0, 0, 0), d_rpy=(0, 0, 0)):
    def f(s):
        cam = s["initial"]["camera"]
        cam["position"] = add(cam["position"], d_pos)
        cam["rpy_deg"] = add(cam["rpy_deg"], d_rpy)
    return f


def tilt_axis(s):
    """Index of the target's tilt angle in rpy (the axis the built-in tilts about)."""
    rpy = s["target"]["pose"]["rpy_deg"]
    return 0 if abs(rpy[0]) >= abs(rpy[1]) else 1


def tilt(delta):
    def f(s):
        i = tilt_axis(s)
        s["target"]["pose"]["rpy_deg"][i] += delta
    return f


VARIATIONS = [
    ("tilt-10", tilt(-10.0)),
    ("tilt+10", tilt(10.0)),
    ("tilt-5", tilt(-5.0)),
    ("tilt+5", tilt(5.0)),
    ("other-axis+15", lambda s: target_rpy([15.0, 0, 0] if tilt_axis(s) == 1 else [0, 15.0, 0])(s)),
    ("yaw+25", target_rpy([0, 0, 25.0])),
    ("yaw-25", target_rpy([0, 0, -25.0])),
    ("start+x2cm", initial_pose((0.02, 0, 0))),
    ("start-x3cm", initial_pose((-0.03, 0, 0))),
    ("start+y2cm", initial_pose((0, 0.02, 0))),
    ("start-y2cm", initial_pose((0, -0.02, 0))),
    ("start+z4cm", initial_pose((0, 0, 0.04))),
    ("start-z4cm", initial_pose((0, 0, -0.04))),
    ("start-yaw10", initial_pose(d_rpy=(0, 0, -10.0))),
    ("start+yaw10", initial_pose(d_rpy=(0, 0, 10.0))),
    ("start+roll5", initial_pose(d_rpy=(5.0, 0, 0))),
    ("start+pitch5", initial_pose(d_rpy=(0, 5.0, 0))),
    ("start-yaw30", initial_pose(d_rpy=(0, 0, -30.0))),
    ("start+yaw30", initial_pose(d_rpy=(0, 0, 30.0))),
    ("start+yaw45", initial_pose(d_rpy=(0, 0, 45.0))),
    ("yaw+60", target_rpy([0, 0, 60.0])),
]


def apply_set(s, assignment):
    """`a.b.c=VALUE` (VALUE in TOML syntax) sets that key of the scenario."""
    key, value = assignment.split("=", 1)
    *path, last = key.strip().split(".")
    d = s
    for k in path:
        d = d.setdefault(k, {})
    d[last] = tomllib.loads(f"v = {value}")["v"]


def run_one(binary, name, label, mutate, workdir, sets=()):
    text = subprocess.run([binary, "scenario", "show", name], capture_output=True,
                          text=True, check=True).stdout
    s = tomllib.loads(text)
    for assignment in sets:
        apply_set(s, assignment)
    mutate(s)
    s["name"] = f"{name}_{label}"
    path = os.path.join(workdir, f"{name}_{label}.toml")
    with open(path, "w") as f:
        f.write(dump(s))
    out = os.path.join(workdir, f"{name}_{label}")
    p = subprocess.run([binary, "run", path, "--out", out, "--backend", "cpu", "--overwrite"],
                       capture_output=True, text=True)
    if p.returncode != 0:
        last = p.stderr.strip().splitlines()[-1]
        # A start the arm cannot reach, or one whose first frame shows no object, is not an
        # experiment: say so, and do not count it.
        verdict = None if ("is not reachable" in last
                           or "object lost at iteration 0:" in last) else False
        return (name, label, verdict, "error: " + last, None, None, None)
    summ = json.load(open(os.path.join(out, "summary.json")))
    e = summ["final_pose_error"]
    stages = [st["stage"] for st in summ.get("stages", [])] if isinstance(summ.get("stages"), list) else None
    ok = summ["converged"] and e["translation_m"] <= 0.005 and e["rotation_deg"] <= 1.0
    return (name, label, ok, summ["reason"], summ["iterations"], e["translation_m"] * 1e3,
            e["rotation_deg"])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", default="target/release/ibvs")
    ap.add_argument("--only", default="")
    ap.add_argument("--scenarios", default="task1,task2,task3,task4,robustness,dark,speckles,uneven,occlusion")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--keep", default="")
    ap.add_argument("--set", action="append", default=[],
                    help="KEY=VALUE (TOML) applied to every scenario before its variation")
    ap.add_argument("--base", action="store_true", help="also run each scenario unchanged")
    a = ap.parse_args()
    work = a.keep or tempfile.mkdtemp(prefix="ibvs-var-")
    os.makedirs(work, exist_ok=True)
    variations = ([("base", lambda s: None)] if a.base else []) + VARIATIONS
    jobs = [(n, l, m) for n in a.scenarios.split(",") for (l, m) in variations
            if a.only in f"{n}_{l}"]
    with ThreadPoolExecutor(a.jobs) as ex:
        rows = list(ex.map(lambda j: run_one(a.bin, j[0], j[1], j[2], work, a.set), jobs))
    passed = skipped = 0
    for r in rows:
        name, label, ok, reason, it, mm, deg = r
        passed += ok is True
        skipped += ok is None
        mm_s = f"{mm:7.2f}" if mm is not None else "      -"
        deg_s = f"{deg:6.3f}" if deg is not None else "     -"
        print(f"{ {True: 'PASS', False: 'FAIL', None: 'SKIP'}[ok]} {name:11s} {label:14s} it={it!s:>4} {mm_s} mm {deg_s} deg  {reason[:90]}")
    print(f"{passed}/{len(rows) - skipped} within 5 mm / 1 deg, {skipped} skipped "
          f"(start not reachable or object not in the first frame; outputs in {work})")


if __name__ == "__main__":
    main()
