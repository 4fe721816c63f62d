#pragma once
// How many cores this process may use: the default of every "jobs" (replay groups, sweep workers).

namespace rstdem {

/// The environment variable RSTDEM_CORES when set (a whole number >= 1; anything else is an error naming it), else
/// the CPUs this process may run on (sched_getaffinity: taskset, cgroup cpusets), else the hardware threads.
/// Two rstdem processes that each use every core run several times slower than the two on one core each (the
/// engine's OpenMP barriers spin while the other process holds the core; bench/oversubscription.sh), so whoever runs
/// several at once (scripts/test under ctest -j) gives each its share through RSTDEM_CORES.
unsigned available_cores();

}  // namespace rstdem
