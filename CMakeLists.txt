cmake_minimum_required(VERSION 3.18)
project(r2d VERSION 0.1.0 LANGUAGES C CXX)

# Release unless told otherwise: benchmarks and the demo assume an optimised build.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
include(GNUInstallDirs)

option(R2D_WERROR "Treat compiler warnings as errors" OFF)
option(R2D_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(R2D_BUILD_TESTS "Build the test suite" ON)
option(R2D_BUILD_BENCHMARKS "Build the benchmarks (with the test suite)" ON)
option(R2D_BUILD_JAVA "Build a Java jar of the LCM types (for lcm-spy) when a JDK is present" ON)
option(R2D_FUZZ "Build the libFuzzer targets (clang; ASan + UBSan; tools/fuzz.sh)" OFF)

set(R2D_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion)
if(R2D_WERROR)
  list(APPEND R2D_WARNINGS -Werror)
endif()

# The same arithmetic on every processor: GCC fuses a * b + c into one
# rounding by default wherever the ISA has FMA (arm64 always does; the
# x86-64 baseline does not), which moves results in the last bits and, in
# exp(), by far more (tools/cross-arm64.sh found the portable evaluator and
# its test disagreeing by 1e-13 relative on arm64). Only the evaluator's
# explicitly AVX2 + FMA path fuses (onboard/CMakeLists.txt).
add_compile_options(-ffp-contract=off)

if(R2D_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "R2D_FUZZ needs clang (CC=clang CXX=clang++; tools/fuzz.sh sets them)")
  endif()
  # Every library is instrumented for coverage; only the fuzz binaries link
  # libFuzzer's main.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
  add_compile_definitions(R2D_SANITIZED=1)
endif()

if(R2D_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
  add_compile_definitions(R2D_SANITIZED=1)  # tests shorten their soaks
endif()

# ---- dependencies (Debian packages only; tools/setup.sh installs them) ----
find_package(PkgConfig REQUIRED)
pkg_check_modules(LCM REQUIRED IMPORTED_TARGET lcm)
find_program(LCM_GEN lcm-gen REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(octomap REQUIRED)
find_package(NLopt REQUIRED)
find_package(assimp REQUIRED)
# The study's reference learner (trainer only): Debian's libxgboost-dev C API.
# Its CMake file names only a NONE configuration, so found by path.
find_path(XGBOOST_INCLUDE_DIR xgboost/c_api.h REQUIRED)
find_library(XGBOOST_LIBRARY xgboost REQUIRED)
add_library(r2d::xgboost UNKNOWN IMPORTED)
set_target_properties(r2d::xgboost PROPERTIES IMPORTED_LOCATION "${XGBOOST_LIBRARY}"
                      INTERFACE_INCLUDE_DIRECTORIES "${XGBOOST_INCLUDE_DIR}")
find_package(Threads REQUIRED)

include(tools/packaging/r2dOpenCV.cmake)
r2d_find_opencv(GLOBAL MODULES core imgproc imgcodecs)

if(R2D_BUILD_TESTS)
  find_package(GTest REQUIRED)
  find_package(benchmark REQUIRED)
  enable_testing()
endif()

add_subdirectory(lcmtypes)
add_subdirectory(onboard)
add_subdirectory(trainer)
add_subdirectory(tools)
add_subdirectory(tools/packaging)
if(R2D_BUILD_TESTS)
  add_subdirectory(tests)
elseif(R2D_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
