#!/bin/bash
# Two threads against one, on a machine whose cores may differ in speed (a VM's vCPUs, a hybrid CPU). Settles the
# shear box once, then runs its shear phase ROUNDS times in turn: one thread pinned to each CPU (taskset), one
# thread unpinned (the issue's plain `--threads 1`), `--threads 2`, and two independent one-thread runs at once,
# pinned to CPU 0 and 1. Prints the medians and the two-thread ratio against each one-thread figure, and against
# two ceilings: the sum of the pinned one-thread speeds (each CPU alone) and the sum of the side-by-side pair (both
# CPUs busy at once, as two threads keep them: a host that slows one vCPU while the other runs shows here), and the
# core-to-core latency between CPU 0 and 1 before and after (bench/core_latency.cpp), and how often each CPU is taken
# away before and after (bench/cpu_gaps.cpp).
# Usage: bench/threads.sh [ROUNDS=5] [RSTDEM=build/pipeline/rstdem] [SHEAR_STEPS=3000]
set -euo pipefail
rounds=${1:-5}
here=$(cd "$(dirname "$0")" && pwd)
rstdem=${2:-$here/../build/pipeline/rstdem}
steps=${3:-3000}
cpus=$(nproc)
if [ "$cpus" -lt 2 ]; then echo "bench/threads.sh: needs 2 CPUs, this machine has $cpus" >&2; exit 2; fi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$rstdem" bench shear-box --settle-steps 10000 --shear-steps 100 --save-settled "$work/settled.h5" > /dev/null
# A probe of bench/ (NAME.cpp, ARGS...): the project's build of it, else a copy compiled here.
probe() {
  local name=$1; shift
  if [ -x "$here/../build/bench/$name" ]; then
    "$here/../build/bench/$name" "$@"
  elif [ -x "$work/$name" ] || ${CXX:-c++} -O2 -pthread "$here/$name.cpp" -o "$work/$name" 2> /dev/null; then
    "$work/$name" "$@"
  else
    echo "$name: not measured (no C++ compiler for bench/$name.cpp)"
  fi
}
# The host's placement of the two CPUs (bench/core_latency.cpp): what a cache line between them costs, before and
# after the rounds (a VM's vCPUs may move).
latency() { probe core_latency 0 1; }
# How often the host takes each CPU away, and for how long (bench/cpu_gaps.cpp): two threads in lock step wait for
# each other's gaps.
gaps() { probe cpu_gaps "$1" 1; }
latency_before=$(latency)
gaps_before="$(gaps 0); $(gaps 1)"
run() {  # label, then the command prefix
  local label=$1; shift
  "$@" "$rstdem" bench shear-box --from-settled "$work/settled.h5" --shear-steps "$steps" $threads_opt |
    sed -n "s/^phase shear: \([0-9.e+]*\) particle-steps.*KE = \(.*\)$/$label \1 \2/p" | tee -a "$work/log"
}
for r in $(seq "$rounds"); do
  threads_opt="--threads 1"
  run cpu0 taskset -c 0
  run cpu1 taskset -c 1
  run unpinned env
  threads_opt="--threads 2"
  run threads2 env
  # the host's placement right after this round's two-thread run (one line per round)
  latency | sed -n 's/.*one-way cache-line transfer \([0-9]*\) ns.*/latency \1/p' >> "$work/latency"
  threads_opt="--threads 1"
  run pair0 taskset -c 0 & run pair1 taskset -c 1; wait
done
echo "uptime: $(uptime)"
echo "before the rounds: $latency_before"
echo "after the rounds:  $(latency)"
echo "CPU gaps before the rounds: $gaps_before"
echo "CPU gaps after the rounds:  $(gaps 0); $(gaps 1)"
touch "$work/latency"
python3 - "$work/log" "$work/latency" <<'PY'
import statistics, sys
rates, energies = {}, set()
latencies = [float(line.split()[1]) for line in open(sys.argv[2])]
for line in open(sys.argv[1]):
    label, rate, ke = line.split(None, 2)
    rates.setdefault(label, []).append(float(rate))
    energies.add(ke.strip())
med = {k: statistics.median(v) for k, v in rates.items()}
for k in ('cpu0', 'cpu1', 'unpinned', 'threads2', 'pair0', 'pair1'):
    v = rates[k]
    print(f'{k:9s} median {med[k]:.3e} particle-steps/s ({len(v)} runs, min {min(v):.3e} max {max(v):.3e})')
two = med['threads2']
fast, slow = max(med['cpu0'], med['cpu1']), min(med['cpu0'], med['cpu1'])
print(f'two threads / one thread unpinned: {two / med["unpinned"]:.2f}x')
print(f'two threads / one thread on the faster CPU: {two / fast:.2f}x; on the slower CPU: {two / slow:.2f}x')
print(f'two threads / (sum of the pinned one-thread speeds, {fast + slow:.3e}): {100 * two / (fast + slow):.0f} %')
pairs = [a + b for a, b in zip(rates['pair0'], rates['pair1'])]
side = statistics.median(pairs)
print(f'two one-thread runs side by side: sum median {side:.3e} ({len(pairs)} pairs, min {min(pairs):.3e} max {max(pairs):.3e}),'
      f' {100 * side / (fast + slow):.0f} % of the CPUs alone')
print(f'two threads / (the side-by-side sum): {100 * two / side:.0f} %')
print(f'the CPUs differ by {fast / slow:.2f}x; twice the efficiency against the CPUs alone: {2 * two / (fast + slow):.2f}x'
      f' (what that efficiency gives on two equal, independent cores)')
if latencies:
    print('two-thread runs, round by round (1e6 particle-steps/s) with the core-to-core latency after each: ' +
          ', '.join(f'{r / 1e6:.2f} ({l:.0f} ns)' for r, l in zip(rates['threads2'], latencies)))
print('same kinetic energy in every run (bit-identical results):', 'yes' if len(energies) == 1 else f'NO: {energies}')
PY
