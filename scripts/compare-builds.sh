#!/usr/bin/env bash
# Speed of two builds of biofilm-ib, alternated block by block in one
# script so that the shared machine's drift hits both alike:
#   scripts/compare-builds.sh OLD_BINARY NEW_BINARY [ROUNDS]
# prints each block's µs/step and the medians per grid, and their ratio.
set -euo pipefail
old=$1; new=$2; rounds=${3:-5}
declare -A times
for r in $(seq "$rounds"); do
  for grid in 128x64 256x128; do
    for which in old new; do
      bin=$old; [ "$which" = new ] && bin=$new
      us=$("$bin" bench --grid "$grid" --steps 2000 --no-cells --threads 1 2>/dev/null \
        | sed -n 's/.*: \([0-9.]*\) µs\/step.*/\1/p' | head -1)
      echo "round $r $grid $which $us µs/step"
      times[$grid-$which]="${times[$grid-$which]:-} $us"
    done
  done
done
median() { tr ' ' '\n' | grep -v '^$' | sort -g | awk '{a[NR]=$1} END {print (NR%2 ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2)}'; }
for grid in 128x64 256x128; do
  mo=$(echo "${times[$grid-old]}" | median); mn=$(echo "${times[$grid-new]}" | median)
  echo "$grid: median old $mo µs/step, new $mn µs/step, new/old $(awk -v a="$mn" -v b="$mo" 'BEGIN {printf "%.3f", a/b}')"
done
