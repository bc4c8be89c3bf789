cmake_minimum_required(VERSION 3.20)
project(cohpack VERSION 0.1 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(COHPACK_BUILD_TESTS "Build the Catch2 tests" ON)
option(COHPACK_BUILD_BENCH "Build the benchmarks" ON)
option(COHPACK_WERROR "Treat warnings as errors" OFF)

option(COHPACK_NATIVE "Compile for this machine's CPU (-march=native); results do not change" ON)

add_compile_options(-Wall -Wextra)
# The 8-lane Pack is passed by value only between functions of this project, built with the same
# flags; GCC's note that its calling convention differs with and without AVX-512 (every build
# without -march=native) is about mixing such builds, which never happens.
add_compile_options(-Wno-psabi)
# Value-safe code generation: no fused multiply-add contraction (it rounds once instead of twice,
# so results would depend on the CPU and the flags), and sqrt without errno (one instruction
# instead of an instruction, a test and a possible call). With these, -march=native gives the
# same numbers as a generic x86-64 build, bit for bit (tests/test_regression.cpp), 13-18% faster.
add_compile_options(-ffp-contract=off -fno-math-errno)
if(COHPACK_NATIVE)
  add_compile_options(-march=native)
endif()
if(COHPACK_WERROR)
  add_compile_options(-Werror)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(tomlplusplus REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(OpenMP)

add_subdirectory(sim)
add_subdirectory(voronoi)
add_subdirectory(campaign)
if(EXISTS ${PROJECT_SOURCE_DIR}/viz/CMakeLists.txt)
  add_subdirectory(viz)
endif()
add_subdirectory(app)
if(COHPACK_BUILD_BENCH)
  add_subdirectory(bench)
endif()

if(COHPACK_BUILD_TESTS)
  enable_testing()
  find_package(Catch2 2 REQUIRED)
  add_subdirectory(tests)
endif()
