# RST analysis: export readers, steady state / peak detection, QC, yield loci, Mohr circles, statistics.
# Depends on nothing DEM-related (see docs/architecture.md).
file(GLOB RSTDEM_ANALYSIS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(rstdem_analysis ${RSTDEM_ANALYSIS_SOURCES})
target_include_directories(rstdem_analysis PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_include_directories(rstdem_analysis SYSTEM PUBLIC ${Boost_INCLUDE_DIRS})
target_link_libraries(rstdem_analysis PUBLIC rstdem_common Eigen3::Eigen PRIVATE OpenMP::OpenMP_CXX)  # OpenMP: parallel file parsing
