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

option(R2D_WERROR "Treat compiler warnings as errors" OFF)
option(R2D_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(R2D_BUILD_TESTS "Build the test suite" ON)
option(R2D_BUILD_JAVA "Build a Java jar of the LCM types (for lcm-spy) when a JDK is present" ON)
option(R2D_FUZZ "Build the libFuzzer targets (clang; ASan + UBSan; tools/fuzz.sh)" OFF)

set(R2D_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion)
if(R2D_WERROR)
  list(APPEND R2D_WARNINGS -Werror)
endif()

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
find_package(Threads REQUIRED)

# Debian's split OpenCV dev packages ship neither a CMake config nor a .pc
# file (those come with the full libopencv-dev), so find the three modules
# we use directly.
find_path(OpenCV_INCLUDE_DIR opencv2/core.hpp PATH_SUFFIXES opencv4 REQUIRED)
foreach(_m core imgproc imgcodecs)
  find_library(OpenCV_${_m}_LIBRARY opencv_${_m} REQUIRED)
  add_library(r2d_opencv_${_m} INTERFACE)
  target_include_directories(r2d_opencv_${_m} SYSTEM INTERFACE ${OpenCV_INCLUDE_DIR})
  target_link_libraries(r2d_opencv_${_m} INTERFACE ${OpenCV_${_m}_LIBRARY})
  add_library(r2d::opencv_${_m} ALIAS r2d_opencv_${_m})
endforeach()

if(R2D_BUILD_TESTS)
  find_package(GTest REQUIRED)
  find_package(benchmark REQUIRED)
  enable_testing()
endif()

add_subdirectory(lcmtypes)
add_subdirectory(onboard)
add_subdirectory(trainer)
add_subdirectory(tools)
if(R2D_BUILD_TESTS)
  add_subdirectory(tests)
elseif(R2D_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
