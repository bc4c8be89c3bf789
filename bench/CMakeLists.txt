add_executable(bench_step bench_step.cpp)
target_link_libraries(bench_step PRIVATE cohpack_sim)
target_compile_definitions(bench_step PRIVATE COHPACK_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
set_target_properties(bench_step PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)

add_executable(bench_vtk_encoding bench_vtk_encoding.cpp)
target_link_libraries(bench_vtk_encoding PRIVATE cohpack_viz)
set_target_properties(bench_vtk_encoding PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)

add_executable(bench_analysis bench_analysis.cpp)
target_link_libraries(bench_analysis PRIVATE cohpack_voronoi cohpack_sim)
target_compile_definitions(bench_analysis PRIVATE COHPACK_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
set_target_properties(bench_analysis PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)

add_executable(bench_render bench_render.cpp)
target_link_libraries(bench_render PRIVATE cohpack_viz)
set_target_properties(bench_render PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
