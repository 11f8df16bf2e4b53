# A planner's first contact with r2d, built against an *installed* r2d:
#   cmake -S tools/examples/planner_stub -B build-example -DCMAKE_PREFIX_PATH=PREFIX
cmake_minimum_required(VERSION 3.18)
project(r2d_planner_stub LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(r2d 0.1 REQUIRED)

add_executable(planner_stub planner_stub.cpp)
target_compile_options(planner_stub PRIVATE -Wall -Wextra -Werror)
target_link_libraries(planner_stub PRIVATE r2d::core r2d::lcmtypes)
