# Tests of viz/: VTK frames and series, headless renders (DISPLAY unset) and plots.
file(GLOB COHPACK_VIZ_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
add_executable(cohpack_viz_tests main.cpp ${COHPACK_VIZ_TEST_SOURCES})
# cohpack_viz brings VTK, libOSMesa, the OSMesa shim and -rdynamic (its usage requirements);
# expat parses the written XML as a reader other than the VTK that wrote it.
find_package(EXPAT REQUIRED)
# libtheora's decoder (libtheora-dev, which libvtk9-dev depends on) decodes the movies: a decoder
# other than the VTK writer that encoded them.
find_library(COHPACK_THEORADEC_LIBRARY NAMES theoradec REQUIRED)
find_library(COHPACK_TEST_OGG_LIBRARY NAMES ogg REQUIRED)
find_path(COHPACK_THEORA_INCLUDE_DIR theora/theoradec.h REQUIRED)
target_include_directories(cohpack_viz_tests SYSTEM PRIVATE ${COHPACK_THEORA_INCLUDE_DIR})
target_link_libraries(cohpack_viz_tests PRIVATE cohpack_viz Catch2::Catch2 EXPAT::EXPAT
  ${COHPACK_THEORADEC_LIBRARY} ${COHPACK_TEST_OGG_LIBRARY})
target_compile_definitions(cohpack_viz_tests PRIVATE COHPACK_BINARY="$<TARGET_FILE:cohpack>")
add_dependencies(cohpack_viz_tests cohpack)
include(Catch)
catch_discover_tests(cohpack_viz_tests TEST_PREFIX "viz/")
