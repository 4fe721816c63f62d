// The sanitizer build's defaults (cmake -DRSTDEM_SANITIZE=ON; README, "Sanitizers"), linked into rstdem and every
// test executable of that build only. The runtimes call these hooks at start-up, so every process checks the same
// way, whether ctest, a test, mpirun or a user starts it; ASAN_OPTIONS, LSAN_OPTIONS and UBSAN_OPTIONS still override.

// The fast unwinder stays (fast_unwind_on_malloc=0 gives fuller leak stacks but deadlocked in llvmpipe: its LLVM JIT
// allocates inside libgcc's unwinder lock while registering frames). Leaks whose stacks end in a library without frame
// pointers are therefore matched by the module of their first frame below.
extern "C" [[gnu::visibility("default"), gnu::used]] const char* __asan_default_options() {
  return "detect_leaks=1";
}

extern "C" [[gnu::visibility("default"), gnu::used]] const char* __ubsan_default_options() {
  return "print_stacktrace=1:halt_on_error=1";
}

// Only Mesa's off-screen context (OSMesaMakeCurrent and its driver state, made once per process by VTK's render
// window), which keeps its memory until the process ends, by design; every allocation of rstdem's own code is still
// checked. It is the only suppression the suite needs on Debian 12 (README, "Sanitizers": LSan's "Suppressions used"
// names it for the figure tests' processes only). Open MPI's runtime needs none: an MPI rank checks its leaks before
// MPI_Init (check_leaks_now_not_at_exit in common/leak_check.hpp).
extern "C" [[gnu::visibility("default"), gnu::used]] const char* __lsan_default_suppressions() {
  return "leak:libOSMesa.so\n";
}
