#!/usr/bin/env bash
# One-shot benchmark of the GPU front end against the fast CPU path and, when a Python venv with
# opencv-python-headless and numpy is given, OpenCV's equivalent pipeline on one core, all in
# one run. Writes benches/gpu-<host>-<date>-<size>.json and .txt; paste the figures into
# RESULTS.md.
#
# Usage: benches/gpu_bench.sh [extra `ibvs bench` arguments]
#   environment: VENV=<dir> (OpenCV comparison), FRAMES=256, BATCHES="1 8 32 128",
#   WGPU_BACKEND=vulkan, WGPU_ADAPTER_NAME=<substring> (adapter choice), IBVS_BIN=<path>.
set -euo pipefail
cd "$(dirname "$0")/.."
FRAMES=${FRAMES:-256}
BATCHES=${BATCHES:-"1 8 32 128"}
stem="benches/gpu-$(hostname)-$(date +%Y%m%d-%H%M)"
if [ -n "${IBVS_BIN:-}" ]; then bin=$IBVS_BIN; else
  cargo build --release --locked --bin ibvs
  bin=target/release/ibvs
fi
export WGPU_BACKEND="${WGPU_BACKEND:-vulkan}"
{
  date -u
  uptime
  command -v nvidia-smi >/dev/null && nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv || true
  # Per-stage times, single-frame latency and batched frames/s at three sizes, the fast CPU path
  # beside each (same frames, same run). The largest size in batches of 4: a batch of 16 needs
  # 200 MB buffers, above a software adapter's 128 MiB storage binding limit.
  for sb in 640x480:16 1920x1080:16 4096x3072:4; do
    "$bin" bench --backend gpu --size "${sb%:*}" --frames 64 --batch "${sb#*:}" --json "$@" \
      >"$stem-${sb%:*}.json"
    echo "JSON: $stem-${sb%:*}.json"
  done
  # VGA throughput across batch sizes.
  for b in $BATCHES; do
    "$bin" bench --backend gpu --size 640x480 --frames "$FRAMES" --batch "$b" "$@"
  done
  # OpenCV's pipeline on one core (and `ibvs stream --backend cpu`), same machine, same run.
  if [ -n "${VENV:-}" ]; then
    VENV="$VENV" IBVS_BIN="$bin" FRAMES=200 REPEATS=5 benches/opencv_compare.sh
  fi
  uptime
} 2>&1 | tee "$stem.txt"
