# voronoi/: radical (Laguerre) Voronoi tessellation of a packing and the local solid fraction,
# with voro++. Depends on sim/ and Debian's voro++-dev (headers in /usr/include/voro++, the
# library libvoro++; no pkg-config file, no CMake package).
find_path(COHPACK_VORO_INCLUDE_DIR voro++/voro++.hh REQUIRED)
find_library(COHPACK_VORO_LIBRARY NAMES voro++ REQUIRED)

add_library(cohpack_voronoi STATIC voronoi.cpp)
target_include_directories(cohpack_voronoi PUBLIC ${PROJECT_SOURCE_DIR})
target_include_directories(cohpack_voronoi SYSTEM PRIVATE ${COHPACK_VORO_INCLUDE_DIR})
target_link_libraries(cohpack_voronoi PUBLIC cohpack_sim PRIVATE ${COHPACK_VORO_LIBRARY})
