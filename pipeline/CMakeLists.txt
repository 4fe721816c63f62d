# The pipeline library (config, stages: analyse, replay, calibrate, compare, diagnose, report) and the CLI rstdem.
file(GLOB RSTDEM_PIPELINE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
list(REMOVE_ITEM RSTDEM_PIPELINE_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/src/main.cpp)
add_library(rstdem_pipeline ${RSTDEM_PIPELINE_SOURCES})
target_include_directories(rstdem_pipeline PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(rstdem_pipeline PUBLIC rstdem_analysis rstdem_dem rstdem_viz Boost::program_options MPI::MPI_CXX)

add_executable(rstdem src/main.cpp)
target_link_libraries(rstdem PRIVATE rstdem_pipeline)
if(TARGET rstdem_sanitizer_defaults)
  target_link_libraries(rstdem PRIVATE rstdem_sanitizer_defaults)
endif()
