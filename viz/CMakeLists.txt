# Visualisation: VTK XML particle/contact/wall frames, off-screen (OSMesa) figures, the HTML report.
# Reads plain result structs only; it depends on neither rst_analysis nor dem.
file(GLOB RSTDEM_VIZ_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(rstdem_viz ${RSTDEM_VIZ_SOURCES})
target_include_directories(rstdem_viz PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_include_directories(rstdem_viz SYSTEM PRIVATE ${OSMESA_INCLUDE_DIR})
# libOSMesa must come before the VTK libraries on the link line (see viz/src/offscreen_context.cpp).
target_link_libraries(rstdem_viz PUBLIC rstdem_common ${OSMESA_LIBRARY} ${VTK_LIBRARIES})
vtk_module_autoinit(TARGETS rstdem_viz MODULES ${VTK_LIBRARIES})
# The GLX stand-ins in offscreen_context.cpp must be in every executable that links rstdem_viz (-u pulls the
# object file out of the static library) and be exported so libGLEW's lookups bind to them.
set(RSTDEM_GLX_STANDINS glXGetProcAddressARB glXGetProcAddress glXGetCurrentDisplay glXQueryVersion
    glXGetClientString glXGetCurrentContext)
foreach(sym IN LISTS RSTDEM_GLX_STANDINS)
  target_link_options(rstdem_viz INTERFACE "LINKER:-u,${sym}" "LINKER:--export-dynamic-symbol=${sym}")
endforeach()
