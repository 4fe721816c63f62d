// available_cores() (common/cores.hpp): RSTDEM_CORES when set, else the CPUs this process may run on.
#include <gtest/gtest.h>
#include <sched.h>

#include <cstdlib>
#include <optional>
#include <stdexcept>
#include <string>

#include "rstdem/common/cores.hpp"

namespace {

// Sets RSTDEM_CORES for one scope and puts back what was there (scripts/test sets it for the whole suite).
class CoresEnv {
public:
  explicit CoresEnv(const char* value) {
    if (const char* old = std::getenv("RSTDEM_CORES")) old_ = old;
    if (value) ::setenv("RSTDEM_CORES", value, 1);
    else ::unsetenv("RSTDEM_CORES");
  }
  ~CoresEnv() {
    if (old_) ::setenv("RSTDEM_CORES", old_->c_str(), 1);
    else ::unsetenv("RSTDEM_CORES");
  }

private:
  std::optional<std::string> old_;
};

TEST(AvailableCores, TheEnvironmentVariableSetsTheShare) {
  CoresEnv env("3");
  EXPECT_EQ(rstdem::available_cores(), 3u);
}

TEST(AvailableCores, WithoutTheVariableTheCpusThisProcessMayRunOn) {
  CoresEnv env(nullptr);
  cpu_set_t set;
  CPU_ZERO(&set);
  ASSERT_EQ(sched_getaffinity(0, sizeof set, &set), 0);
  EXPECT_EQ(rstdem::available_cores(), static_cast<unsigned>(CPU_COUNT(&set)));
}

TEST(AvailableCores, ABadValueIsAnErrorNamingTheVariableAndTheValue) {
  for (const char* bad : {"0", "-2", "two", "1.5", "2x"}) {
    CoresEnv env(bad);
    try {
      rstdem::available_cores();
      ADD_FAILURE() << "accepted RSTDEM_CORES=" << bad;
    } catch (const std::runtime_error& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find("RSTDEM_CORES"), std::string::npos) << what;
      EXPECT_NE(what.find(std::string("'") + bad + "'"), std::string::npos) << what;
    }
  }
}

}  // namespace
