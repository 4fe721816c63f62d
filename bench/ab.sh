#!/bin/bash
# Two rstdem binaries in turn on the shear box's shear phase (the A/B comparisons of bench/README.md): settles once
# with the first binary, then PAIRS times the old and then the new one, each run printing its particle-steps/s, the
# core-to-core latency right after it (bench/core_latency.cpp; a VM's vCPUs may move) and, with threads, each
# thread's pair-pass, kick and mixed-particle times; then the medians. Copy the binaries aside before rebuilding.
# Usage: bench/ab.sh PAIRS OLD_RSTDEM NEW_RSTDEM [THREADS=2] [SHEAR_STEPS=3000]
set -euo pipefail
if [ $# -lt 3 ]; then sed -n '2,6p' "$0" >&2; exit 2; fi
pairs=$1; old=$2; new=$3; threads=${4:-2}; steps=${5:-3000}
here=$(cd "$(dirname "$0")" && pwd)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$old" bench shear-box --settle-steps 10000 --shear-steps 100 --save-settled "$work/settled.h5" > /dev/null
latency() {
  if [ -x "$here/../build/bench/core_latency" ]; then
    "$here/../build/bench/core_latency" 0 1 | sed -n 's/.*one-way cache-line transfer \([0-9]*\) ns.*/\1 ns/p'
  else
    echo "-"
  fi
}
for r in $(seq "$pairs"); do
  for side in old new; do
    bin=${!side}
    out=$("$bin" bench shear-box --from-settled "$work/settled.h5" --shear-steps "$steps" --threads "$threads")
    rate=$(echo "$out" | sed -n 's/^phase shear: \([0-9.e+]*\) particle-steps.*/\1/p')
    phases=$(echo "$out" | sed -n 's/^time, phase shear, thread \([0-9]*\): pair passes \([0-9.]*\) s, walls [0-9.]* s, kick \([0-9.]*\) s, then the mixed particles \([0-9.]*\) s.*/thread \1: pairs \2 kick \3 mixed \4;/p' | tr '\n' ' ')
    echo "$side $rate latency $(latency) $phases" | tee -a "$work/log"
  done
done
for side in old new; do
  grep "^$side " "$work/log" | awk -v s="$side" '{print $2}' | sort -g |
    awk -v s="$side" '{a[NR] = $1} END {printf "%s median: %.4g particle-steps/s (%d runs)\n", s, (NR % 2 ? a[(NR + 1) / 2] : (a[NR / 2] + a[NR / 2 + 1]) / 2), NR}'
done
