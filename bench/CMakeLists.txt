# Benchmarks are run through the CLI (`rstdem bench ...`) and the scripts in this folder; see bench/README.md.
# The probes that bench/threads.sh runs, the core-to-core latency and the CPUs' gaps (built with the project so that
# they keep compiling; the script compiles copies of its own when there is no build of them).
find_package(Threads REQUIRED)
add_executable(core_latency core_latency.cpp)
target_link_libraries(core_latency PRIVATE Threads::Threads)
add_executable(cpu_gaps cpu_gaps.cpp)
target_link_libraries(cpu_gaps PRIVATE Threads::Threads)
