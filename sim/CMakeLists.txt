# sim/: the solver (particles, laws, walls, neighbours, integrator, insertion, scenes, state I/O,
# checkpoints, analysis, the run loop). Eigen, toml++ and nlohmann-json only.
add_library(cohpack_sim STATIC
  material.cpp
  laws.cpp
  contact_model.cpp
  scene.cpp
  state.cpp
  state_io.cpp
  fileio.cpp
  rng.cpp
  insertion.cpp
  checkpoint.cpp
  run_folder.cpp
  neighbour_list.cpp
  system.cpp
  run.cpp
  check.cpp
  frame_arrays.cpp
  text.cpp
  memory.cpp
  analysis.cpp
)
target_include_directories(cohpack_sim PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(cohpack_sim PUBLIC Eigen3::Eigen tomlplusplus::tomlplusplus nlohmann_json::nlohmann_json)
if(OpenMP_CXX_FOUND)
  target_link_libraries(cohpack_sim PUBLIC OpenMP::OpenMP_CXX)
endif()
