add_executable(cohpack main.cpp)
target_link_libraries(cohpack PRIVATE cohpack_sim cohpack_campaign cohpack_voronoi cohpack_viz CLI11::CLI11)
set_target_properties(cohpack PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
