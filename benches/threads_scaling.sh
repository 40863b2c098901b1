#!/usr/bin/env bash
# Frames per second of `ibvs stream --backend cpu` against --threads, side by side: each thread
# count in turn, ROUNDS times, on the same raw gray8 frames (stdin a regular file, so several
# threads read by position); prints the best (highest) frames/s of each, its ratio to the first
# thread count's best, the median over rounds of the ratio within a round (the runs of a round
# follow each other, so a slow minute of the host slows both), the cores kept busy (frames/s
# times CPU time per frame), whether every run's output equals the first one's byte for byte,
# and the load average before and after (the machine must be quiet for a fair number).
#
# Usage: benches/threads_scaling.sh [FRAMES_FILE]
#   environment: WIDTH=640 HEIGHT=480 ROUNDS=7 THREADS="1 2" IBVS_BIN=target/release/ibvs
#   FRAMES=1000 (frames generated when no FRAMES_FILE is given; needs python3 with numpy, from
#   VENV if set, as benches/opencv_compare.sh)
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
WIDTH=${WIDTH:-640}
HEIGHT=${HEIGHT:-480}
ROUNDS=${ROUNDS:-7}
THREADS=${THREADS:-1 2}
BIN=${IBVS_BIN:-$ROOT/target/release/ibvs}
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT

if [ $# -ge 1 ]; then
    FRAMES_FILE=$1
else
    FRAMES_FILE=$WORK/frames.gray
    PY=python3
    if [ -n "${VENV:-}" ]; then PY="$VENV/bin/python"; fi
    "$PY" - "${FRAMES:-1000}" "$WIDTH" "$HEIGHT" "$FRAMES_FILE" <<'PYEOF'
import sys
import numpy as np
n, w, h, path = int(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
# A dark ellipse moving over an uneven, noisy background (as benches/opencv_compare.sh).
rng = np.random.default_rng(2026)
yy, xx = np.mgrid[0:h, 0:w].astype(np.float64)
with open(path, "wb") as f:
    for i in range(n):
        bg = 150 + 60 * np.sin(xx / 200.0 + i * 0.05) * np.cos(yy / 150.0)
        cx, cy = w / 2 + w / 8 * np.cos(i * 0.1), h / 2 + h / 10 * np.sin(i * 0.1)
        inside = ((xx - cx) / (w / 5)) ** 2 + ((yy - cy) / (h / 7)) ** 2 <= 1
        img = np.where(inside, 50.0, bg) + rng.normal(0, 8, (h, w))
        f.write(np.clip(img, 0, 255).astype(np.uint8).tobytes())
PYEOF
fi
FRAMES=$(($(stat -c %s "$FRAMES_FILE") / (WIDTH * HEIGHT)))
cat "$FRAMES_FILE" > /dev/null # into the page cache
echo "load average before: $(cut -d' ' -f1-3 /proc/loadavg)"
declare -A best cpu ratios
first=${THREADS%% *}
"$BIN" stream --backend cpu --threads "$first" --width "$WIDTH" --height "$HEIGHT" \
    < "$FRAMES_FILE" > "$WORK/expected.jsonl" 2> /dev/null
same=yes
for _ in $(seq "$ROUNDS"); do
    for t in $THREADS; do
        start=$(date +%s.%N)
        /usr/bin/time -f '%U %S' -o "$WORK/time" "$BIN" stream --backend cpu --threads "$t" \
            --width "$WIDTH" --height "$HEIGHT" < "$FRAMES_FILE" > "$WORK/out.jsonl" 2> /dev/null
        end=$(date +%s.%N)
        cmp -s "$WORK/out.jsonl" "$WORK/expected.jsonl" || same=no
        fps=$(awk -v n="$FRAMES" -v a="$start" -v b="$end" 'BEGIN { printf "%.1f", n / (b - a) }')
        ms=$(awk -v n="$FRAMES" '{ printf "%.4f", ($1 + $2) / n * 1e3 }' "$WORK/time")
        if awk -v a="$fps" -v b="${best[$t]:-0}" 'BEGIN { exit !(a > b) }'; then
            best[$t]=$fps
            cpu[$t]=$ms
        fi
        if [ "$t" = "$first" ]; then
            round_first=$fps
        fi
        ratios[$t]+="$(awk -v a="$fps" -v b="$round_first" 'BEGIN { printf "%.3f", a / b }') "
    done
done
echo "load average after:  $(cut -d' ' -f1-3 /proc/loadavg)"
echo "$FRAMES frames of ${WIDTH}x${HEIGHT}, $(nproc) cores, best of $ROUNDS alternating runs"
echo "threads  frames/s  vs first  CPU ms/frame (user+sys, that run)  cores busy  median round ratio"
for t in $THREADS; do
    ratio=$(awk -v a="${best[$t]}" -v b="${best[$first]}" 'BEGIN { printf "%.2f", a / b }')
    busy=$(awk -v f="${best[$t]}" -v c="${cpu[$t]}" 'BEGIN { printf "%.2f", f * c / 1e3 }')
    median=$(echo "${ratios[$t]}" | tr ' ' '\n' | grep . | sort -g \
        | awk '{ v[NR] = $1 } END { printf "%.2f", (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2 }')
    printf '%7s  %8s  %7sx  %33s  %10s  %17sx\n' "$t" "${best[$t]}" "$ratio" "${cpu[$t]}" "$busy" "$median"
done
echo "output identical to --threads $first in every run: $same"
