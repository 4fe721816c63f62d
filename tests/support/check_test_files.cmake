# A test process's files (support/scratch.hpp) from outside: run one test that leaves a file in its folder, with TMPDIR set to an
# empty folder; after a passing run nothing may be left there, and with RSTDEM_KEEP_TEST_FILES=1 the file must be.
# cmake -DTEST_BINARY=... -DTEST_FILTER=... -DFILE_NAME=... -DWORK=... -P check_test_files.cmake
foreach(v TEST_BINARY TEST_FILTER FILE_NAME WORK)
  if(NOT DEFINED ${v})
    message(FATAL_ERROR "check_test_files.cmake: -D${v}=... missing")
  endif()
endforeach()
file(REMOVE_RECURSE "${WORK}")
foreach(keep 0 1)
  file(MAKE_DIRECTORY "${WORK}/${keep}")
  execute_process(COMMAND ${CMAKE_COMMAND} -E env TMPDIR=${WORK}/${keep} RSTDEM_KEEP_TEST_FILES=${keep}
                          ${TEST_BINARY} --gtest_filter=${TEST_FILTER}
                  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE out)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${TEST_BINARY} --gtest_filter=${TEST_FILTER} failed (${rc}):\n${out}")
  endif()
  if(NOT out MATCHES "1 test")
    message(FATAL_ERROR "the filter ${TEST_FILTER} ran no single test:\n${out}")
  endif()
  file(GLOB_RECURSE left "${WORK}/${keep}/*")
  if(keep EQUAL 0 AND left)
    message(FATAL_ERROR "a passing run left files behind: ${left}")
  endif()
  if(keep EQUAL 1 AND NOT left MATCHES "rstdem_tests_[0-9]+/${FILE_NAME}")
    message(FATAL_ERROR "RSTDEM_KEEP_TEST_FILES=1 did not keep ${FILE_NAME}: found '${left}'\n${out}")
  endif()
endforeach()
file(REMOVE_RECURSE "${WORK}")
