// The tests' own file handling (support/scratch.hpp): what the end of a test process does with its folder. That the
// end really runs it is checked from outside, by TestFiles.RemovedAfterAPassingRunKeptWhenAsked (tests/CMakeLists.txt).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include <unistd.h>

#include "scratch.hpp"

namespace fs = std::filesystem;

TEST(TestFiles, RemovedWhenAllPassedKeptWhenATestFailedOrWhenAsked) {
  auto folder_with_a_file = [](const std::string& name) {
    const fs::path d = rstdem::test::fresh_scratch_dir(name);
    fs::create_directories(d / "sub");
    std::ofstream(d / "sub" / "out.csv") << "x_m\n1\n";
    return d;
  };
  const fs::path passed = folder_with_a_file("end_passed"), failed = folder_with_a_file("end_failed"),
                 asked = folder_with_a_file("end_asked");
  std::ostringstream log;
  EXPECT_TRUE(rstdem::test::end_scratch(passed, true, false, log));
  EXPECT_FALSE(fs::exists(passed));
  EXPECT_EQ(log.str(), "") << "a passing run says nothing";
  EXPECT_FALSE(rstdem::test::end_scratch(failed, false, false, log));
  EXPECT_TRUE(fs::exists(failed / "sub" / "out.csv")) << "a failed run keeps what it wrote";
  EXPECT_NE(log.str().find(failed.string()), std::string::npos) << "and names the folder: " << log.str();
  EXPECT_NE(log.str().find("a test failed"), std::string::npos) << log.str();
  log.str("");
  EXPECT_FALSE(rstdem::test::end_scratch(asked, true, true, log));
  EXPECT_TRUE(fs::exists(asked / "sub" / "out.csv")) << "RSTDEM_KEEP_TEST_FILES keeps it";
  EXPECT_NE(log.str().find("RSTDEM_KEEP_TEST_FILES"), std::string::npos) << log.str();
  EXPECT_EQ(rstdem::test::scratch_root(), fs::temp_directory_path() / ("rstdem_tests_" + std::to_string(::getpid())));
}
