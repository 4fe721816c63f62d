#pragma once
// Where the tests write their files: one folder per test process under the system's temporary directory
// (ctest runs every test as a process of its own, two at a time in scripts/test, so names cannot collide across
// processes). The folder is removed when the process ends with all its tests passed, and kept, with its path on
// stderr, when one failed, so that what a failing test wrote can be looked at. RSTDEM_KEEP_TEST_FILES=1 keeps it
// in any case. Before this, every run of the suite left about 550 MB in /tmp (the diagnosis tests' replays).
#include <filesystem>
#include <ostream>
#include <string>

namespace rstdem::test {

/// The process's folder, <temp>/rstdem_tests_<pid> (created when missing).
const std::filesystem::path& scratch_root();

/// scratch_root() / name, not created (a file's or a folder's path).
std::filesystem::path scratch_path(const std::string& name);

/// scratch_root() / name as an empty folder (emptied if it exists).
std::filesystem::path fresh_scratch_dir(const std::string& name);

/// What the end of the test process does with a folder of test files: removes it when every test passed and
/// nobody asked to keep it (returns true), else leaves it and names it, and why, on `log` (stderr at the end).
bool end_scratch(const std::filesystem::path& root, bool all_passed, bool keep, std::ostream& log);

/// The whole of a file (one the test or the program under test wrote) as text; "" when it cannot be read, so that
/// the test's expectation on the content is what fails.
std::string slurp(const std::filesystem::path& path);

}  // namespace rstdem::test
