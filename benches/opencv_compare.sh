#!/usr/bin/env bash
# Times OpenCV's equivalent of the ibvs front end (closing with the disk as kernel, the gain of
# eq. 2.7, THRESH_OTSU, the opening, cv2.moments) on one thread against `ibvs stream --backend
# cpu`, both pinned to the same core, on the same frames in the same run, and prints the ratio.
#
# Usage: benches/opencv_compare.sh
#   environment: FRAMES=200 WIDTH=640 HEIGHT=480 CORE=0 REPEATS=3 PROFILE=release
#   THREADS=1: with THREADS=N, both sides run N threads (OpenCV's cv2.setNumThreads(N), ibvs
#   stream --threads N) pinned to the cores CORES (default: CORE alone for one thread, 0..N-1
#   otherwise).
#   VENV=<dir> reuses a virtual environment that already has opencv-python-headless and numpy;
#   IBVS_BIN=<path> times that binary instead of building one.
# Both sides are timed in CPU time (process time of the Python process with one OpenCV thread;
# user + system time of the ibvs child, start-up included) and in wall time: on a shared machine
# the CPU times are the comparable numbers.
# Needs python3 (with venv) and network access the first time; the venv is kept under target/.
set -euo pipefail

ROOT=$(cd "$(dirname "$0")/.." && pwd)
FRAMES=${FRAMES:-200}
WIDTH=${WIDTH:-640}
HEIGHT=${HEIGHT:-480}
CORE=${CORE:-0}
REPEATS=${REPEATS:-3}
THREADS=${THREADS:-1}
if [ "$THREADS" = 1 ]; then CORES=${CORES:-$CORE}; else CORES=${CORES:-$(seq -s, 0 $((THREADS - 1)))}; fi
VENV=${VENV:-$ROOT/target/opencv-bench-venv}

if [ ! -x "$VENV/bin/python" ]; then
    python3 -m venv "$VENV"
    "$VENV/bin/pip" install --quiet --upgrade pip
    "$VENV/bin/pip" install --quiet opencv-python-headless numpy
fi
PY="$VENV/bin/python"

PROFILE=${PROFILE:-release}
if [ -n "${IBVS_BIN:-}" ]; then
    BIN="$IBVS_BIN"
else
    (cd "$ROOT" && cargo build --profile "$PROFILE" --locked --quiet --bin ibvs)
    if [ "$PROFILE" = dev ]; then BIN="$ROOT/target/debug/ibvs"; else BIN="$ROOT/target/$PROFILE/ibvs"; fi
fi

WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT

cat > "$WORK/bench.py" <<'PYEOF'
import json, os, resource, subprocess, sys, time
import numpy as np
import cv2

frames_n, w, h, threads, repeats = (int(x) for x in sys.argv[1:6])
binary, work, cores = sys.argv[6], sys.argv[7], sys.argv[8]
core_set = {int(c) for c in cores.split(",")}
cv2.setNumThreads(threads)

# Frames: a dark ellipse moving over an uneven, noisy background with speckles.
rng = np.random.default_rng(2026)
yy, xx = np.mgrid[0:h, 0:w].astype(np.float64)
frames = []
for i in range(frames_n):
    bg = 150 + 60 * np.sin(xx / 200.0 + i * 0.05) * np.cos(yy / 150.0)
    cx, cy = w / 2 + w / 8 * np.cos(i * 0.1), h / 2 + h / 10 * np.sin(i * 0.1)
    inside = ((xx - cx) / (w / 5)) ** 2 + ((yy - cy) / (h / 7)) ** 2 <= 1
    img = np.where(inside, 50.0, bg) + rng.normal(0, 8, (h, w))
    speck = rng.random((h, w))
    img[speck < 0.005] = 0
    img[speck > 0.995] = 255
    frames.append(np.clip(img, 0, 255).astype(np.uint8))
path = os.path.join(work, "frames.gray")
with open(path, "wb") as f:
    for fr in frames:
        f.write(fr.tobytes())

def disk(r):
    y, x = np.mgrid[-r:r + 1, -r:r + 1]
    return (x * x + y * y <= r * r).astype(np.uint8)

K10, K2 = disk(10), disk(2)
N = w * h
S_IDX = np.arange(511, dtype=np.int64)

def pipeline_fast(img):
    # OpenCV's own gain: saturate(round(k I + k C)) in floating point.
    c = cv2.morphologyEx(img, cv2.MORPH_CLOSE, K10)
    k = 255.0 * N / float(cv2.sumElems(img)[0])
    e = cv2.addWeighted(img, k, c, k, 0.0)
    t, b = cv2.threshold(e, 0, 255, cv2.THRESH_BINARY_INV | cv2.THRESH_OTSU)
    m = cv2.morphologyEx(b, cv2.MORPH_OPEN, K2)
    return t, cv2.moments(m, binaryImage=True)

def pipeline_exact(img):
    # The exact integer gain of docs/reference.md 2.3, as a 511-entry table on I + C.
    c = cv2.morphologyEx(img, cv2.MORPH_CLOSE, K10)
    s = int(img.sum(dtype=np.uint64))
    table = np.minimum(255, (2 * 255 * N * S_IDX + s) // (2 * s)).astype(np.uint8)
    e = np.take(table, cv2.add(img, c, dtype=cv2.CV_16U))
    t, b = cv2.threshold(e, 0, 255, cv2.THRESH_BINARY_INV | cv2.THRESH_OTSU)
    m = cv2.morphologyEx(b, cv2.MORPH_OPEN, K2)
    return t, cv2.moments(m, binaryImage=True)

os.sched_setaffinity(0, core_set)
def best_ms(fn):
    """Best of `repeats` runs over all frames: (CPU ms per frame, wall ms per frame)."""
    cpu, wall = float("inf"), float("inf")
    for _ in range(repeats):
        c0, t0 = time.process_time(), time.perf_counter()
        for fr in frames:
            fn(fr)
        cpu = min(cpu, (time.process_time() - c0) / len(frames) * 1e3)
        wall = min(wall, (time.perf_counter() - t0) / len(frames) * 1e3)
    return cpu, wall

for fr in frames[:5]:
    pipeline_fast(fr)
ocv_fast = best_ms(pipeline_fast)
ocv_exact = best_ms(pipeline_exact)
ocv_close = best_ms(lambda fr: cv2.morphologyEx(fr, cv2.MORPH_CLOSE, K10))

# ibvs stream, pinned to the same core, reading the same frames from a file on stdin.
ibvs_cpu, ibvs_wall, lines = float("inf"), float("inf"), None
for _ in range(repeats):
    with open(path, "rb") as fin:
        r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        p = subprocess.run(["taskset", "-c", cores, binary, "stream", "--backend", "cpu",
                            "--width", str(w), "--height", str(h), "--threads", str(threads)],
                           stdin=fin, capture_output=True, check=True)
        wall = (time.perf_counter() - t0) / frames_n * 1e3
        r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = ((r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)) / frames_n * 1e3
    ibvs_cpu, ibvs_wall = min(ibvs_cpu, cpu), min(ibvs_wall, wall)
    lines = p.stdout.decode().splitlines()

agree = 0
for fr, line in zip(frames, lines):
    t, m = pipeline_exact(fr)
    j = json.loads(line)
    if (not j["lost"] and int(t) == j["threshold"] and int(m["m00"]) == j["moments"]["m00"]
            and int(m["m10"]) == j["moments"]["m10"] and int(m["m01"]) == j["moments"]["m01"]):
        agree += 1

print(f"frames: {frames_n} of {w}x{h}, {threads} thread(s) on cores {cores}, best of {repeats}; ms per frame (CPU / wall)")
print(f"cpu: {open('/proc/cpuinfo').read().split('model name')[1].split(':')[1].splitlines()[0].strip()}")
row = lambda name, v: print(f"{name:44s} {v[0]:8.3f} / {v[1]:8.3f}")
row(f"opencv {cv2.__version__} closing only", ocv_close)
row("opencv pipeline (addWeighted gain)", ocv_fast)
row("opencv pipeline (exact table gain)", ocv_exact)
row("ibvs stream --backend cpu (whole process)", (ibvs_cpu, ibvs_wall))
print(f"frames where threshold and m00, m10, m01 agree with OpenCV (exact gain): {agree}/{frames_n}")
ocv = min(ocv_fast[0], ocv_exact[0])
print(f"ratio, CPU time (faster OpenCV pipeline / ibvs): {ocv / ibvs_cpu:6.2f}x")
print(f"ratio, wall time (faster OpenCV pipeline / ibvs): {min(ocv_fast[1], ocv_exact[1]) / ibvs_wall:6.2f}x")
PYEOF

"$PY" "$WORK/bench.py" "$FRAMES" "$WIDTH" "$HEIGHT" "$THREADS" "$REPEATS" "$BIN" "$WORK" "$CORES"
