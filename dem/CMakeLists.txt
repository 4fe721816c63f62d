# DEM engine: particles (SoA), neighbour search, integrator, contact sub-models, walls, periodicity, checkpoints.
# Sources in src/ and its sub-folders (contact/, walls/, ...) are picked up automatically.
file(GLOB_RECURSE RSTDEM_DEM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(rstdem_dem ${RSTDEM_DEM_SOURCES})
target_include_directories(rstdem_dem PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(rstdem_dem PUBLIC rstdem_common Eigen3::Eigen Boost::program_options OpenMP::OpenMP_CXX)
# No FMA contraction (only matters with -march=native / RSTDEM_NATIVE): the threaded force loop rounds each
# pair's half into a buffer, the serial loop into the sum; both must round the same (docs/dem-engine.md).
target_compile_options(rstdem_dem PUBLIC -ffp-contract=off)
# sqrt without errno and no user-visible FP traps (nothing reads errno or the FP flags): lets the contact lanes'
# square roots vectorise and their selects be if-converted (contact/lanes.hpp). Neither changes a result.
target_compile_options(rstdem_dem PUBLIC -fno-math-errno -fno-trapping-math)
