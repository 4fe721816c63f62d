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
# Wall time is what the target (< 2 s) is about; CPU time (user + sys) is printed too because on a shared,
# overloaded machine wall time mostly measures the wait for a core.
walls=(); cpus=()
for i in 1 2 3; do
  /usr/bin/time -f "%e %U %S" -o "$tmp/time" "$rstdem" analyse "$tmp/exports" --exclude-sigma-sh-Pa 400 --out "$tmp/out" --quiet
  read -r wall user sys < "$tmp/time"
  walls+=("$wall"); cpus+=("$(echo "$user + $sys" | bc -l)")
done
med() { printf '%s\n' "$@" | sort -g | sed -n 2p; }
printf 'rstdem analyse: %d exports; wall %s s (median %s s); cpu %s s (median %s s); load average %s\n' \
  "$n" "${walls[*]}" "$(med "${walls[@]}")" "${cpus[*]}" "$(med "${cpus[@]}")" "$(cut -d' ' -f1 /proc/loadavg)"
