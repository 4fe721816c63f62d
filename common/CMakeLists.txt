# Small shared utilities: errors that name file/line/field, HDF5 RAII helpers, CSV tokenising.
file(GLOB RSTDEM_COMMON_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(rstdem_common ${RSTDEM_COMMON_SOURCES})
target_include_directories(rstdem_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_include_directories(rstdem_common SYSTEM PUBLIC ${HDF5_INCLUDE_DIRS})
target_link_libraries(rstdem_common PUBLIC ${HDF5_C_LIBRARIES} nlohmann_json::nlohmann_json Boost::program_options)
# The sanitizer build's runtime defaults (sanitizer/defaults.cpp): objects linked into each executable, since the
# runtimes look the hooks up by name and a static library's member nobody calls would not be linked.
if(RSTDEM_SANITIZE)
  add_library(rstdem_sanitizer_defaults OBJECT sanitizer/defaults.cpp)
endif()
