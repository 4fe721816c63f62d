#pragma once
// The leak check of the sanitizer build (RSTDEM_SANITIZE; README, "Sanitizers"); outside that build nothing here does
// anything.
#if defined(__SANITIZE_ADDRESS__)
#include <sanitizer/lsan_interface.h>
#endif

namespace rstdem {

/// Runs the leak check now instead of at the process's end, so that what the process allocates from here on is not
/// checked. Only for a process that hands itself to a third-party runtime whose leaks no suppression can name: an
/// Open MPI rank (Debian 12's Open MPI 4.1 left one block of 32 bytes a rank whose only frame lies in no known module,
/// not allocated in MPI_Init or MPI_Finalize by the calling thread, and found or not depending on the unwinder, so on
/// stale stack contents). The same rstdem code runs leak-checked outside MPI (the sweep's local mode and its tests).
inline void check_leaks_now_not_at_exit() {
#if defined(__SANITIZE_ADDRESS__)
  __lsan_do_leak_check();
#endif
}

}  // namespace rstdem
