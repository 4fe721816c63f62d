#include "scratch.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <iostream>
#include <iterator>
#include <system_error>

namespace rstdem::test {
namespace {

bool root_made = false;  // whether any test asked for the folder

bool keep_requested() {
  const char* keep = std::getenv("RSTDEM_KEEP_TEST_FILES");
  return keep && *keep && std::string(keep) != "0";
}

// Removes the folder after the last test when every test passed (a global environment's TearDown runs once all
// tests have ended, their results final).
class ScratchCleanup : public ::testing::Environment {
 public:
  void TearDown() override {
    if (root_made) end_scratch(scratch_root(), ::testing::UnitTest::GetInstance()->Passed(), keep_requested(), std::cerr);
  }
};

// Registered when this file is linked, i.e. when a test uses the functions below.
[[maybe_unused]] ::testing::Environment* const cleanup = ::testing::AddGlobalTestEnvironment(new ScratchCleanup);

}  // namespace

const std::filesystem::path& scratch_root() {
  static const std::filesystem::path root =
      std::filesystem::temp_directory_path() / ("rstdem_tests_" + std::to_string(::getpid()));
  // made again when gone: with --gtest_repeat the environment's TearDown removes it after each passing round
  std::filesystem::create_directories(root);
  root_made = true;
  return root;
}

std::filesystem::path scratch_path(const std::string& name) { return scratch_root() / name; }

bool end_scratch(const std::filesystem::path& root, bool all_passed, bool keep, std::ostream& log) {
  if (all_passed && !keep) {
    std::error_code ec;
    std::filesystem::remove_all(root, ec);
    if (!ec) return true;
    log << "test files: could not remove " << root << ": " << ec.message() << "\n";
    return false;
  }
  log << "test files kept in " << root << (all_passed ? " (RSTDEM_KEEP_TEST_FILES)" : " (a test failed)") << "\n";
  return false;
}

std::filesystem::path fresh_scratch_dir(const std::string& name) {
  const std::filesystem::path d = scratch_path(name);
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}

std::string slurp(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

}  // namespace rstdem::test
