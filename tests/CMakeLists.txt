file(GLOB COHPACK_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
add_executable(cohpack_tests main.cpp ${COHPACK_TEST_SOURCES})
target_link_libraries(cohpack_tests PRIVATE cohpack_sim cohpack_campaign cohpack_voronoi Catch2::Catch2)
target_compile_definitions(cohpack_tests PRIVATE
  COHPACK_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  COHPACK_BINARY="$<TARGET_FILE:cohpack>")
add_dependencies(cohpack_tests cohpack)
include(Catch)
# Passive waiting: on a shared CI machine, spinning OpenMP threads make the 2-thread tests 10x slower.
catch_discover_tests(cohpack_tests WORKING_DIRECTORY ${PROJECT_BINARY_DIR}
  PROPERTIES ENVIRONMENT "OMP_WAIT_POLICY=passive")
add_subdirectory(viz)
