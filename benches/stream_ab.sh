#!/usr/bin/env bash
# Compares the CPU time of `ibvs stream --backend cpu` between binaries, side by side: each
# binary in turn, ROUNDS times, on the same raw gray8 frames, pinned to one core; prints the
# best (lowest) task-clock per frame of each. On a shared machine the best of several
# alternating runs is the comparable number.
#
# Usage: benches/stream_ab.sh FRAMES_FILE BIN [BIN...]
#   environment: WIDTH=640 HEIGHT=480 CORE=0 ROUNDS=9
# FRAMES_FILE holds raw 8-bit frames back to back (e.g. the frames.gray that
# benches/opencv_compare.sh writes, repeated); needs `perf` (perf stat) and `taskset`.
set -euo pipefail
WIDTH=${WIDTH:-640}
HEIGHT=${HEIGHT:-480}
CORE=${CORE:-0}
ROUNDS=${ROUNDS:-9}
FRAMES_FILE=$1
shift
FRAMES=$(($(stat -c %s "$FRAMES_FILE") / (WIDTH * HEIGHT)))
OUT=$(mktemp)
trap 'rm -f "$OUT"' EXIT
declare -A best
for _ in $(seq "$ROUNDS"); do
    for bin in "$@"; do
        perf stat -x, -e task-clock -o "$OUT" taskset -c "$CORE" "$bin" stream --backend cpu \
            --width "$WIDTH" --height "$HEIGHT" < "$FRAMES_FILE" > /dev/null 2>&1
        ms=$(awk -F, -v n="$FRAMES" '/task-clock/ { printf "%.4f", $1 / n }' "$OUT")
        best[$bin]=$(awk -v a="$ms" -v b="${best[$bin]:-1e9}" 'BEGIN { print (a < b) ? a : b }')
    done
done
echo "$FRAMES frames of ${WIDTH}x${HEIGHT}, core $CORE, best of $ROUNDS; CPU ms per frame (task-clock, whole process)"
for bin in "$@"; do
    printf '%8s  %s\n' "${best[$bin]}" "$bin"
done
