#!/usr/bin/env bash
# The Python binding's cost per frame: `ibvs.FrontEnd("cpu").moments(frame)` called from Python
# on VGA frames against `ibvs bench --backend cpu --size 640x480` (the same fast CPU path called
# from Rust, its median single-frame latency, on frames drawn the same way), both pinned to one
# core, alternated REPEATS times in one run; the best of each side is compared (the run least
# disturbed by other work). Beside it, on the very same frames in the same process: one
# `moments(frame)` call per frame against one `moments_batch(frames)` call for all of them (a
# loop in Rust): the difference is what each call's crossing into Python costs.
#
# Usage: VENV=<venv with the ibvs package installed> benches/python_overhead.sh
#   environment: FRAMES=200 REPEATS=5 CORE=0; IBVS_BIN=<path> times that binary instead of a
#   release build (build both in the release profile: `pip install ./python` does).
set -euo pipefail

ROOT=$(cd "$(dirname "$0")/.." && pwd)
FRAMES=${FRAMES:-200}
REPEATS=${REPEATS:-5}
CORE=${CORE:-0}
: "${VENV:?set VENV to a venv with the ibvs package installed (pip install ./python)}"
if [ -n "${IBVS_BIN:-}" ]; then
    BIN="$IBVS_BIN"
else
    (cd "$ROOT" && cargo build --release --locked --quiet --bin ibvs)
    BIN="$ROOT/target/release/ibvs"
fi

"$VENV/bin/python" - "$BIN" "$FRAMES" "$REPEATS" "$CORE" <<'PYEOF'
import json, os, platform, statistics, subprocess, sys, time
import numpy as np
import ibvs

binary, frames_n, repeats, core = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
w, h = 640, 480
# The frames `ibvs bench` makes: a dark ellipse (semi-axes 0.2 W, 0.15 H) at a random place on
# an unevenly lit background (150 + 60 u / W), uniform noise of +-12 gray levels.
rng = np.random.default_rng(2026)
v, u = np.mgrid[0:h, 0:w]
frames = []
for _ in range(frames_n):
    cx, cy = w * rng.uniform(0.3, 0.7), h * rng.uniform(0.3, 0.7)
    inside = ((u - cx) / (0.2 * w)) ** 2 + ((v - cy) / (0.15 * h)) ** 2 <= 1
    base = np.where(inside, 40, 150 + (60 * u) // w)
    frames.append(np.clip(base + rng.integers(-12, 13, (h, w)), 0, 255).astype(np.uint8))

os.sched_setaffinity(0, {core})
fe = ibvs.FrontEnd("cpu")

def python_median_ms():
    fe.moments(frames[0])  # warm-up, as ibvs bench does
    t = []
    for f in frames:
        t0 = time.perf_counter_ns()
        fe.moments(f)
        t.append(time.perf_counter_ns() - t0)
    return statistics.median(t) / 1e6

def rust_median_ms():
    out = subprocess.run(["taskset", "-c", str(core), binary, "bench", "--backend", "cpu",
                          "--size", f"{w}x{h}", "--frames", str(frames_n), "--json"],
                         check=True, capture_output=True, text=True).stdout
    report = json.loads(out)
    report = report[0] if isinstance(report, list) else report
    return report["latency_ms"], report.get("isa")

stack = np.stack(frames)

def calls_and_batch_ms():
    """Mean ms per frame: one call per frame, then one batch call for all frames."""
    t0 = time.perf_counter()
    for f in frames:
        fe.moments(f)
    t1 = time.perf_counter()
    fe.moments_batch(stack)
    t2 = time.perf_counter()
    return (t1 - t0) / frames_n * 1e3, (t2 - t1) / frames_n * 1e3

rows = []
for k in range(repeats):
    rust, isa = rust_median_ms()
    py = python_median_ms()
    calls, batch = calls_and_batch_ms()
    rows.append((rust, py, calls, batch))
    print(f"run {k + 1}: ibvs bench {rust:.4f} ms, Python FrontEnd.moments {py:.4f} ms "
          f"({100 * (py / rust - 1):+.1f} %); same frames: calls {calls:.4f} ms, "
          f"one batch {batch:.4f} ms ({100 * (calls / batch - 1):+.1f} %)")
best = [min(r[i] for r in rows) for i in range(4)]
print(f"{platform.processor() or platform.machine()}, core {core}, isa {isa}, {frames_n} VGA "
      f"frames, best of {repeats}: ibvs bench {best[0]:.4f} ms/frame, Python "
      f"{best[1]:.4f} ms/frame: the binding adds {100 * (best[1] / best[0] - 1):+.1f} %; "
      f"calls {best[2]:.4f} against one batch {best[3]:.4f} ms/frame: "
      f"{1000 * (best[2] - best[3]):+.1f} us ({100 * (best[2] / best[3] - 1):+.1f} %) per call")
PYEOF
