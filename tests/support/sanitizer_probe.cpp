// The sanitizer build's self-check (RSTDEM_SANITIZE; tests/CMakeLists.txt): `sanitizer_probe overflow|leak|clean`
// makes one heap overflow, one leak in this (rstdem's own) code, or nothing, so that the tests can see that the
// instrumentation is on and that the leak suppressions of common/sanitizer/defaults.cpp do not hide our own leaks.
#include <cstdio>
#include <cstring>
#include <string>

int main(int argc, char** argv) {
  const std::string what = argc > 1 ? argv[1] : "";
  if (what == "overflow") {
    volatile int n = 8;
    int* a = new int[static_cast<std::size_t>(n)];
    a[n] = 1;  // one past the end
    std::printf("%d\n", a[0]);
    delete[] a;
  } else if (what == "leak") {
    int* volatile a = new int[16];
    std::memset(a, 0, 16 * sizeof(int));
    a = nullptr;  // the only pointer gone: a leak
  } else if (what != "clean") {
    std::fprintf(stderr, "usage: sanitizer_probe overflow|leak|clean\n");
    return 2;
  }
  std::printf("probe %s done\n", what.c_str());
  return 0;
}
