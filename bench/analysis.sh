#!/usr/bin/env bash
# Benchmark of `rstdem analyse` on ~1000 raw exports (84 replicates x 12 cells = 1008 files, ~16 MB), median of 3.
# Usage: bench/analysis.sh [path/to/rstdem]   (default: build-analysis/pipeline/rstdem, else build/pipeline/rstdem)
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
rstdem="${1:-}"
if [[ -z "$rstdem" ]]; then
  for c in "$here/build-analysis/pipeline/rstdem" "$here/build/pipeline/rstdem"; do
    [[ -x "$c" ]] && rstdem="$c" && break
  done
fi
[[ -x "$rstdem" ]] || { echo "rstdem binary not found; pass its path" >&2; exit 2; }
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
"$rstdem" synth-rst --out "$tmp/exports" --replicates 84 --seed 1 >/dev/null
n=$(ls "$tmp/exports" | wc -l)
times=()
for i in 1 2 3; do
  s=$(date +%s.%N)
  "$rstdem" analyse "$tmp/exports" --exclude-sigma-sh-Pa 400 --out "$tmp/out" --quiet
  e=$(date +%s.%N)
  times+=("$(echo "$e - $s" | bc -l)")
done
median=$(printf '%s\n' "${times[@]}" | sort -g | sed -n 2p)
printf 'rstdem analyse: %d exports, runs %s s, median %.3f s\n' "$n" "${times[*]}" "$median"
