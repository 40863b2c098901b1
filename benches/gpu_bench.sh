#!/usr/bin/env bash
# One-shot benchmark of the GPU front end against the fast CPU path and, when a Python venv with
# opencv-python-headless and numpy is given, OpenCV's equivalent pipeline on one core, all in
# one run. Writes benches/gpu-<host>-<date>.json and .txt; paste the figures into RESULTS.md.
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
  # beside each (same frames, same run).
  "$bin" bench --backend gpu --size 640x480 --size 1920x1080 --size 4096x3072 \
    --frames 64 --batch 16 --json "$@" >"$stem.json"
  echo "JSON: $stem.json"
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
