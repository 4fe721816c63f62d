#include "rstdem/common/cores.hpp"

#include <sched.h>

#include <algorithm>
#include <cstdlib>
#include <stdexcept>
#include <string>
#include <thread>

namespace rstdem {

unsigned available_cores() {
  if (const char* env = std::getenv("RSTDEM_CORES"); env && *env) {
    const std::string text(env);
    char* end = nullptr;
    const long n = std::strtol(text.c_str(), &end, 10);
    if (*end != '\0' || n < 1 || n > 4096)
      throw std::runtime_error("environment variable RSTDEM_CORES: expected a whole number of cores >= 1, got '" + text + "'");
    return static_cast<unsigned>(n);
  }
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof set, &set) == 0 && CPU_COUNT(&set) > 0) return static_cast<unsigned>(CPU_COUNT(&set));
  return std::max(1u, std::thread::hardware_concurrency());
}

}  // namespace rstdem
