# The paper's Tables 2-7 (data/paper/paper-tables.csv), built in for `cohpack report`;
# editing the CSV re-runs CMake.
set(COHPACK_PAPER_TABLES ${PROJECT_SOURCE_DIR}/data/paper/paper-tables.csv)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${COHPACK_PAPER_TABLES})
file(READ ${COHPACK_PAPER_TABLES} COHPACK_PAPER_TABLES_TEXT)
configure_file(paper_tables.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/paper_tables.cpp @ONLY)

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
  sweep.cpp
  neighbour_list.cpp
  system.cpp
  run.cpp
  check.cpp
  analysis.cpp
  report.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/paper_tables.cpp
)
target_include_directories(cohpack_sim PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(cohpack_sim PUBLIC Eigen3::Eigen tomlplusplus::tomlplusplus nlohmann_json::nlohmann_json)
if(OpenMP_CXX_FOUND)
  target_link_libraries(cohpack_sim PUBLIC OpenMP::OpenMP_CXX)
endif()
