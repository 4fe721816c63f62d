#!/bin/bash
# Two rstdem processes at once on a 2-core machine (what ctest -j2 or two users' jobs do): each with the engine's
# OpenMP threads on every core (--threads 2) against each on one core (--threads 1), and one --threads 2 run alone.
# The tiny cell's 3-point locus (data/configs/tiny.ini). Prints the median wall time of ROUNDS rounds of each; the
# reason scripts/test gives every test process its share of the cores (RSTDEM_CORES, common/cores.hpp).
# Usage: bench/oversubscription.sh [ROUNDS=3] [RSTDEM=build/pipeline/rstdem]
set -euo pipefail
rounds=${1:-3}
here=$(cd "$(dirname "$0")" && pwd)
rstdem=${2:-$here/../build/pipeline/rstdem}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
printf '[plan]\nname = locus\nsigma_pre_Pa = 4000\nsigma_sh_Pa = 800 1600 3200\n' > "$work/plan.ini"
replay() {  # threads, out -> wall seconds
  local t0=$(date +%s.%N)
  "$rstdem" replay --config "$here/../data/configs/tiny.ini" --test "$work/plan.ini" --out "$work/$2" -q --threads "$1" > /dev/null
  rm -rf "$work/$2"
  awk -v a="$(date +%s.%N)" -v b="$t0" 'BEGIN {print a - b}'
}
pair() {  # threads -> the slower of two side-by-side runs
  replay "$1" a > "$work/a.t" & replay "$1" b > "$work/b.t"; wait
  sort -g "$work/a.t" "$work/b.t" | tail -1
}
median() { sort -g | awk '{v[NR]=$1} END {print v[int((NR+1)/2)]}'; }
alone=(); two=(); one=()
for ((r = 0; r < rounds; ++r)); do
  alone+=("$(replay 2 s)"); two+=("$(pair 2)"); one+=("$(pair 1)")
done
m_alone=$(printf '%s\n' "${alone[@]}" | median)
m_two=$(printf '%s\n' "${two[@]}" | median)
m_one=$(printf '%s\n' "${one[@]}" | median)
printf 'one run, --threads 2:                 %.2f s\n' "$m_alone"
printf 'two at once, --threads 2 each:        %.2f s (the slower of the two)\n' "$m_two"
printf 'two at once, --threads 1 each:        %.2f s (the slower of the two)\n' "$m_one"
printf 'two at once: every core each / one core each = %.2fx\n' "$(awk -v a="$m_two" -v b="$m_one" 'BEGIN {print a / b}')"
