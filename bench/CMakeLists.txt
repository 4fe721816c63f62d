# Benchmarks are run through the CLI (`rstdem bench ...`) and the scripts in this folder; see bench/README.md.
# The core-to-core latency probe that bench/threads.sh runs (built with the project so that it keeps compiling;
# the script compiles a copy of its own when there is no build of it).
find_package(Threads REQUIRED)
add_executable(core_latency core_latency.cpp)
target_link_libraries(core_latency PRIVATE Threads::Threads)
