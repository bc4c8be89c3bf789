# campaign/: runs many scenes and compares them with the paper: `cohpack sweep` (processes, the
# Slurm job array) and `cohpack report` (the paper's tables, the comparison, REPORT.md and
# results.csv). Depends on sim/ only; viz/ draws the report's figures.

# The paper's Tables 2-7 (data/paper/paper-tables.csv), built in for `cohpack report`;
# editing the CSV re-runs CMake.
set(COHPACK_PAPER_TABLES ${PROJECT_SOURCE_DIR}/data/paper/paper-tables.csv)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${COHPACK_PAPER_TABLES})
file(READ ${COHPACK_PAPER_TABLES} COHPACK_PAPER_TABLES_TEXT)
configure_file(paper_tables.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/paper_tables.cpp @ONLY)

add_library(cohpack_campaign STATIC
  sweep.cpp
  collect.cpp
  figures.cpp
  claims.cpp
  write.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/paper_tables.cpp
)
target_include_directories(cohpack_campaign PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(cohpack_campaign PUBLIC cohpack_sim)
