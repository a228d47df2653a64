#!/usr/bin/env bash
# Benchmarks of issue 12 (docs/performance.md, "Recordings"): peak RSS of case 1 on 5, 20 and 80 min of
# simulated features data (memory flat in run length), and ROS1 bag reading throughput.
# Usage: scripts/bench_sources.sh [WORK_DIR]   (default /tmp/dvio-bench-sources; the long data sets are
# written there once by the simulator and reused).  Needs a built tree (BUILD_DIR, default ./build).
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
build="${BUILD_DIR:-$here/build}"
dvio="$build/bin/dvio"
work="${1:-/tmp/dvio-bench-sources}"
mkdir -p "$work"

# A scenario as long as needed: icewater's plan followed by out-and-back transects, so the vehicle
# stays in the simulated world however long it runs.
long="$work/icewater_long.yaml"
if [ ! -f "$long" ]; then
  python3 - "$here/configs/scenarios/icewater.yaml" "$long" <<'PY'
import sys
src, dst = sys.argv[1], sys.argv[2]
lines = open(src).read().split('\n')
out = []
for l in lines:
    out.append(l)
    if l.strip().startswith('- hover: 90'):
        for _ in range(14):
            out += ['    - turn: 180', '    - hover: 10', '    - transect: 40', '    - hover: 30',
                    '    - turn: -180', '    - hover: 10', '    - transect: 40', '    - hover: 40']
open(dst, 'w').write('\n'.join(out).replace('name: icewater', 'name: icewater_long'))
PY
fi
for m in 5 20 80; do
  d="$work/features_${m}min"
  [ -f "$d/features.csv" ] || "$dvio" sim --scenario "$long" --duration $((m * 60)) --camera features -q --out "$d"
done

[ "${DATA_ONLY:-0}" = 1 ] && exit 0  # DATA_ONLY=1: only write the data sets

# Without and with the evaluation (issue 24: the ATE streams with the run, so both stay flat).
for eval_flag in --no-eval ""; do
  echo "## peak RSS of case 1 (dvio run configs/case01.yaml ${eval_flag:-with the evaluation}), taskset -c 0, min of 2 runs"
  for m in 5 20 80; do
    d="$work/features_${m}min"
    best=""
    for rep in 1 2; do
      rss=$( { taskset -c 0 /usr/bin/time -f "%M %e" "$dvio" run "$here/configs/case01.yaml" --data "$d" $eval_flag -q \
                 --out "$work/case01_${m}.tum" --cov "$work/case01_${m}.cov.csv" >"$work/case01_${m}${eval_flag}.txt"; } 2>&1 | tail -1)
      kb=${rss%% *}
      if [ -z "$best" ] || [ "$kb" -lt "${best%% *}" ]; then best="$rss"; fi
    done
    echo "$m min: peak RSS $(( ${best%% *} / 1024 )) MB ($(( ${best%% *} )) KiB), wall ${best##* } s ($(du -sm "$d" | cut -f1) MB of data)"
  done
done

echo "## bag reading (dvio info: every message read and decoded), taskset -c 0, min of 3 runs"
d="$work/features_20min"
for comp in none lz4 bz2; do
  bag="$work/features_20min_$comp.bag"
  [ -f "$bag" ] || "$dvio" convert "$d" --to bag --compression $comp --out "$bag" -q
  msgs=$("$dvio" info "$bag" | awk '/msgs/ {s += $2} END {print s}')
  bytes=$(stat -c %s "$bag")
  best=""
  for rep in 1 2 3; do
    t=$( { taskset -c 0 /usr/bin/time -f "%e" "$dvio" info "$bag" >/dev/null; } 2>&1 | tail -1)
    if [ -z "$best" ] || awk "BEGIN {exit !($t < $best)}"; then best=$t; fi
  done
  awk -v c=$comp -v b=$bytes -v m=$msgs -v t=$best \
    'BEGIN {printf "%s: %.0f MB, %d messages, %.2f s: %.1f MB/s, %.0f messages/s\n", c, b/1e6, m, t, b/1e6/t, m/t}'
done
