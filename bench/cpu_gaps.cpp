// CPU gaps: one thread pinned to a CPU reads the clock in a tight loop for a while and records every gap between
// two reads longer than a threshold, i.e. every time the CPU was taken away (an interrupt in the guest, or the host
// running something else on the vCPU, which the guest does not see as an interrupt). One thread alone loses that
// time once; two threads in lock step (a barrier every step, as the threaded force loop) also wait for the other
// CPU's gaps, so they lose about twice the fraction printed here against two independent processes
// (bench/README.md, "The waits, and two small changes").
// Usage: cpu_gaps [CPU=0] [SECONDS=2] [THRESHOLD_NS=1500]
#include <pthread.h>
#include <sched.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <vector>

int main(int argc, char** argv) {
  const int cpu = argc > 1 ? std::atoi(argv[1]) : 0;
  const double seconds = argc > 2 ? std::atof(argv[2]) : 2.0;
  const long threshold_ns = argc > 3 ? std::atol(argv[3]) : 1500;
  if (!(seconds > 0.0) || threshold_ns <= 0) {
    std::fprintf(stderr, "cpu_gaps: needs a positive SECONDS and THRESHOLD_NS\n");
    return 2;
  }
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(cpu, &set);
  if (pthread_setaffinity_np(pthread_self(), sizeof set, &set) != 0) {
    std::fprintf(stderr, "cpu_gaps: cannot pin to CPU %d\n", cpu);
    return 2;
  }
  using Clock = std::chrono::steady_clock;
  std::vector<long> gaps_ns;
  gaps_ns.reserve(1 << 16);
  const auto start = Clock::now();
  const auto stop = start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
  auto last = start;
  for (;;) {
    const auto now = Clock::now();
    const long gap = std::chrono::duration_cast<std::chrono::nanoseconds>(now - last).count();
    if (gap > threshold_ns) gaps_ns.push_back(gap);
    last = now;
    if (now >= stop) break;
  }
  const double elapsed_ns = std::chrono::duration<double, std::nano>(last - start).count();
  std::sort(gaps_ns.begin(), gaps_ns.end());
  double lost_ns = 0.0;
  for (const long g : gaps_ns) lost_ns += static_cast<double>(g);
  const auto at = [&](double q) { return gaps_ns.empty() ? 0L : gaps_ns[static_cast<std::size_t>(q * static_cast<double>(gaps_ns.size() - 1))]; };
  std::printf("CPU %d gaps (> %ld ns): %.0f per s, %.2f %% of the time, median %.1f us, 90th percentile %.1f us, max %.1f us\n",
              cpu, threshold_ns, 1e9 * static_cast<double>(gaps_ns.size()) / elapsed_ns, 100.0 * lost_ns / elapsed_ns,
              1e-3 * static_cast<double>(at(0.5)), 1e-3 * static_cast<double>(at(0.9)), 1e-3 * static_cast<double>(at(1.0)));
  return 0;
}
