# Shared by every test executable: the per-process folder for the tests' files (support/scratch.hpp), removed when
# all tests of the process passed.
add_library(rstdem_test_support STATIC support/scratch.cpp)
target_include_directories(rstdem_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_link_libraries(rstdem_test_support PUBLIC GTest::gtest)

# One GoogleTest executable per module; every *_test.cpp in the module's folder is part of it, labelled `fast`.
# Files named *_long_test.cpp (the DEM calibration and diagnosis replays, minutes each) form a second executable
# labelled `dem_long`: `ctest -L fast` is the inner loop, `scripts/test` runs both (docs/development.md).
# Tests that need the data folder or the rstdem binary get them through these definitions.
function(rstdem_test_executable target label)
  add_executable(${target} ${ARGN})
  target_link_libraries(${target} PRIVATE ${RSTDEM_TEST_LIBS} rstdem_test_support GTest::gtest GTest::gtest_main)
  if(TARGET rstdem_sanitizer_defaults)
    target_link_libraries(${target} PRIVATE rstdem_sanitizer_defaults)
  endif()
  target_compile_definitions(${target} PRIVATE
    RSTDEM_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    RSTDEM_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
    RSTDEM_BINARY="$<TARGET_FILE:rstdem>")
  target_include_directories(${target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/${RSTDEM_TEST_MODULE})
  # the DEM diagnoses are tens of minutes of replays each; the rest seconds. Their COST starts them first when ctest
  # has no timings of its own yet (a fresh clone), so that the short tests fill the other cores beside them
  # instead of one long test running alone at the end.
  if(label STREQUAL "dem_long")
    set(timeout 3000)
    set(cost 1000)
  else()
    set(timeout 1800)
    set(cost 0)
  endif()
  gtest_discover_tests(${target} DISCOVERY_TIMEOUT 120 PROPERTIES TIMEOUT ${timeout} LABELS ${label} COST ${cost})
  if(TARGET rstdem)
    add_dependencies(${target} rstdem)
  endif()
endfunction()

function(rstdem_test_module name)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${name}/*_test.cpp)
  file(GLOB long_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${name}/*_long_test.cpp)
  if(long_sources)
    list(REMOVE_ITEM sources ${long_sources})
  endif()
  set(RSTDEM_TEST_LIBS ${ARGN})
  set(RSTDEM_TEST_MODULE ${name})
  if(sources)
    rstdem_test_executable(${name}_tests fast ${sources})
  endif()
  if(long_sources)
    rstdem_test_executable(${name}_long_tests dem_long ${long_sources})
  endif()
endfunction()

rstdem_test_module(common rstdem_common)
rstdem_test_module(rst_analysis rstdem_analysis)
rstdem_test_module(dem rstdem_dem)
rstdem_test_module(viz rstdem_viz)
rstdem_test_module(pipeline rstdem_pipeline)
# That a passing test process removes its files, and keeps them when asked (support/check_test_files.cmake).
if(TARGET common_tests)
  add_test(NAME TestFiles.RemovedAfterAPassingRunKeptWhenAsked
           COMMAND ${CMAKE_COMMAND} -DTEST_BINARY=$<TARGET_FILE:common_tests>
                   -DTEST_FILTER=TestFiles.RemovedWhenAllPassedKeptWhenATestFailedOrWhenAsked
                   -DFILE_NAME=end_asked/sub/out.csv
                   -DWORK=${CMAKE_CURRENT_BINARY_DIR}/test_files_check
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/support/check_test_files.cmake)
  set_tests_properties(TestFiles.RemovedAfterAPassingRunKeptWhenAsked PROPERTIES LABELS fast)
endif()
# The sanitizer build checks itself: the instrumentation is on (an overflow is found) and the leak suppressions of
# common/sanitizer/defaults.cpp, which name third-party libraries only, do not hide a leak of our own code.
if(TARGET rstdem_sanitizer_defaults)
  add_executable(sanitizer_probe support/sanitizer_probe.cpp)
  target_link_libraries(sanitizer_probe PRIVATE rstdem_sanitizer_defaults)
  add_test(NAME Sanitizer.FindsAHeapOverflow COMMAND sanitizer_probe overflow)
  set_tests_properties(Sanitizer.FindsAHeapOverflow PROPERTIES
                       PASS_REGULAR_EXPRESSION "AddressSanitizer: heap-buffer-overflow")
  add_test(NAME Sanitizer.FindsALeakOfOurOwnCode COMMAND sanitizer_probe leak)
  set_tests_properties(Sanitizer.FindsALeakOfOurOwnCode PROPERTIES
                       PASS_REGULAR_EXPRESSION "LeakSanitizer: detected memory leaks")
  add_test(NAME Sanitizer.CleanRunPasses COMMAND sanitizer_probe clean)
endif()
