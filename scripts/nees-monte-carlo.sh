#!/usr/bin/env bash
# Consistency over a Monte Carlo run (docs/results.md, "Consistency"): the position and
# orientation NEES of case 6 and case 1 on the 20-minute icewater scenario and of the transect VIO
# (cases 8 and 10), each over SEEDS seeds, with first-estimate Jacobians on and off
# (`--set filter.fej=true|false`), plus case 6's yaw sigma over the run.  One command:
#
#   scripts/nees-monte-carlo.sh            # SEEDS=1-20, about 10 minutes on 2 cores
#
# Environment: BUILD_DIR (default build/), SEEDS (1-20), JOBS (cores), OUT (default
# $BUILD_DIR/nees-mc).  Prints one Markdown table; the runs stay in OUT/<fej>/<set>/runs/.
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
build="${BUILD_DIR:-$here/build}"
seeds="${SEEDS:-1-20}"
jobs="${JOBS:-$(nproc)}"
out="${OUT:-$build/nees-mc}"
dvio="$build/bin/dvio"
[ -x "$dvio" ] || { echo "nees-monte-carlo: $dvio not found: build first (scripts/build.sh)" >&2; exit 1; }

for fej in true false; do
  "$dvio" matrix "$here/configs/case06.yaml" "$here/configs/case01.yaml" --seeds "$seeds" --camera features \
    --set "filter.fej=$fej" --jobs "$jobs" --quiet --out "$out/$fej/icewater"
  "$dvio" matrix "$here/configs/case08.yaml" "$here/configs/case10.yaml" --scenario transect --seeds "$seeds" \
    --camera features --align posyaw --align-window 0 --set "filter.fej=$fej" --jobs "$jobs" --quiet \
    --out "$out/$fej/transect"
done

# One row per (case, fej): runs ok, position NEES mean / max over the seeds (and the seed of the
# max), orientation NEES mean, RMSE planar mean; for case 6 the mean yaw sigma at 200 s and at the
# end, and how many seeds end with a larger yaw sigma than at 200 s.
nees_of() {  # run.json -> "position orientation rmse_planar"
  local j="$1"
  local pos ori rmse
  pos=$(grep -o '"nees": {[^}]*}' "$j" | sed -E 's/.*"position": ([^,}]+).*/\1/')
  ori=$(grep -o '"nees": {[^}]*}' "$j" | sed -E 's/.*"orientation": ([^,}]+).*/\1/')
  rmse=$(grep -o '"rmse_planar_m": [^,]*' "$j" | head -1 | sed -E 's/.*: //')
  echo "${pos:-nan} ${ori:-nan} ${rmse:-nan}"
}
yaw_sigma() {  # traj.cov.csv -> "sigma_yaw_deg_at_200s sigma_yaw_deg_at_end"
  awk -F, 'NR > 1 { if (!a && $1 >= 200) a = sqrt($13) * 57.29578; e = sqrt($13) * 57.29578 }
           END { printf "%.3f %.3f\n", a, e }' "$1"
}

echo "| case | filter.fej | runs ok | NEES position mean | max (seed) | NEES orientation mean | RMSE planar mean (m) | yaw σ at 200 s → end (deg), seeds growing |"
echo "|---|---|---:|---:|---:|---:|---:|---|"
for c in case06 case01 case08 case10; do
  for fej in true false; do
    set_dir="$out/$fej/icewater"
    [ "$c" = case08 ] || [ "$c" = case10 ] && set_dir="$out/$fej/transect"
    n=0; ok=0; sp=0; so=0; sr=0; mx=0; mxs=-; ya=0; ye=0; grow=0
    for d in "$set_dir/runs/$c"/seed*; do
      [ -f "$d/run.json" ] || continue
      n=$((n + 1))
      grep -q '"ok": true' "$d/run.json" || continue
      ok=$((ok + 1))
      read -r p o r < <(nees_of "$d/run.json")
      sp=$(awk -v a="$sp" -v b="$p" 'BEGIN { print a + b }')
      so=$(awk -v a="$so" -v b="$o" 'BEGIN { print a + b }')
      sr=$(awk -v a="$sr" -v b="$r" 'BEGIN { print a + b }')
      if awk -v a="$p" -v b="$mx" 'BEGIN { exit !(a > b) }'; then mx=$p; mxs=${d##*seed}; fi
      if [ "$c" = case06 ]; then
        read -r a e < <(yaw_sigma "$d/traj.cov.csv")
        ya=$(awk -v x="$ya" -v y="$a" 'BEGIN { print x + y }')
        ye=$(awk -v x="$ye" -v y="$e" 'BEGIN { print x + y }')
        awk -v a="$a" -v e="$e" 'BEGIN { exit !(e > a) }' && grow=$((grow + 1))
      fi
    done
    [ "$ok" -gt 0 ] || { echo "| $c | $fej | 0/$n | | | | | |"; continue; }
    yaw=""
    [ "$c" = case06 ] && yaw=$(awk -v a="$ya" -v e="$ye" -v n="$ok" -v g="$grow" \
      'BEGIN { printf "%.2f → %.2f, %d/%d", a / n, e / n, g, n }')
    awk -v c="$c" -v f="$fej" -v ok="$ok" -v n="$n" -v sp="$sp" -v so="$so" -v sr="$sr" -v mx="$mx" -v mxs="$mxs" -v yaw="$yaw" \
      'BEGIN { printf "| %s | %s | %d/%d | %.2f | %.2f (%s) | %.2f | %.3f | %s |\n", c, f, ok, n, sp / ok, mx, mxs, so / ok, sr / ok, yaw }'
  done
done
