cmake_minimum_required(VERSION 3.25)
project(taxirl VERSION 0.1.0 LANGUAGES CXX)

# Release by default: the benchmarks and the training targets assume optimised code.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(TAXIRL_WERROR "Treat compiler warnings as errors (on in CI)" OFF)
option(TAXIRL_NATIVE "Compile for this machine's CPU (-march=native): Eigen picks its vector ISA at compile time" ON)
option(TAXIRL_BUILD_TESTS "Build the tests" ON)
option(TAXIRL_BUILD_BENCH "Build the benchmarks" ON)
option(TAXIRL_BUILD_PYTHON "Build the Python module taxirl (python/; needs pybind11-dev, python3-dev)" ON)
option(TAXIRL_FUZZ "Build the libFuzzer targets of tests/fuzz (clang only; the fuzz preset)" OFF)

add_compile_options(-Wall -Wextra)
if(TAXIRL_WERROR)
  add_compile_options(-Werror)
endif()
if(TAXIRL_NATIVE)
  add_compile_options(-march=native)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    # GCC 12 reports _mm512_undefined_ps() inside its own AVX-512 intrinsics, as Eigen's
    # kernels use them, as "maybe uninitialized" (GCC bug 105593): a false positive that
    # -Werror would turn into a failed build.
    add_compile_options(-Wno-maybe-uninitialized)
  endif()
endif()

find_package(Threads REQUIRED)
find_package(cppzmq 4.9 REQUIRED)
find_package(Protobuf 3.21 REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(spdlog 1.10 REQUIRED)
find_package(CLI11 2.1 REQUIRED)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(PkgConfig REQUIRED)

# Every library includes its headers by folder: "common/game/taxi_world.h".
set(TAXIRL_SOURCE_ROOT ${CMAKE_CURRENT_SOURCE_DIR})

add_subdirectory(proto)
add_subdirectory(common)
add_subdirectory(learner)
add_subdirectory(worker)
add_subdirectory(deploy)

if(TAXIRL_BUILD_TESTS)
  find_package(GTest 1.12 REQUIRED)
  enable_testing()
  add_subdirectory(tests)
endif()
if(TAXIRL_BUILD_PYTHON)
  add_subdirectory(python)
endif()
if(TAXIRL_BUILD_BENCH)
  find_package(benchmark 1.7 REQUIRED)
  add_subdirectory(bench)
endif()
if(TAXIRL_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
