# Tests of viz/: VTK frames and series, headless renders (DISPLAY unset) and plots.
file(GLOB COHPACK_VIZ_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
add_executable(cohpack_viz_tests main.cpp ${COHPACK_VIZ_TEST_SOURCES})
# cohpack_viz brings VTK, libOSMesa, the OSMesa shim and -rdynamic (its usage requirements).
target_link_libraries(cohpack_viz_tests PRIVATE cohpack_viz Catch2::Catch2)
include(Catch)
catch_discover_tests(cohpack_viz_tests TEST_PREFIX "viz/")
