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

// Only third-party libraries that keep memory until the process ends, by design; every allocation of rstdem's own
// code is still checked. Seen in a run of the whole suite on Debian 12 (2026-12-22): libOSMesa, libmpi and
// libopen-pal; the other entries are further libraries of the same two runtimes, listed without a report. Mesa's
// off-screen context (OSMesaMakeCurrent and its driver state, made once per process by VTK's render window) and Open MPI's
// runtime (for the rstdem processes of a test that calls MPI; an MPI rank itself checks before MPI_Init instead, by
// check_leaks_now_not_at_exit in common/leak_check.hpp).
extern "C" [[gnu::visibility("default"), gnu::used]] const char* __lsan_default_suppressions() {
  return "leak:libOSMesa.so\n"
         "leak:libgallium\n"
         "leak:libmpi.so\n"
         "leak:libopen-pal.so\n"
         "leak:libopen-rte.so\n"
         "leak:libhwloc.so\n"
         "leak:libpmix.so\n"
         "leak:libevent\n";
}
