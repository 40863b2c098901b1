#!/usr/bin/env bash
# Benchmarks the GPU front end on a machine with a real GPU and writes the numbers to
# benches/gpu-<host>-<date>.json plus a short text summary; paste them into RESULTS.md.
# Usage: benches/gpu_bench.sh [extra `ibvs bench` arguments]
set -euo pipefail
cd "$(dirname "$0")/.."
out="benches/gpu-$(hostname)-$(date +%Y%m%d-%H%M).json"
cargo build --release --locked
bin=target/release/ibvs
command -v nvidia-smi >/dev/null && nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv || true
# Adapter selection: WGPU_BACKEND=vulkan and WGPU_ADAPTER_NAME=<substring> pick the device.
export WGPU_BACKEND="${WGPU_BACKEND:-vulkan}"
# Single-frame latency and batched throughput at the three sizes; VGA with large batches too.
"$bin" bench --backend gpu --size 640x480 --size 1920x1080 --size 4096x3072 \
  --frames 200 --batch 16 --json "$@" >"$out"
for b in 1 32 128; do
  "$bin" bench --backend gpu --size 640x480 --frames 1024 --batch "$b" "$@"
done
# The CPU reference at VGA for comparison (slow: few frames).
"$bin" bench --backend reference --size 640x480 --frames 5
echo "JSON written to $out"
