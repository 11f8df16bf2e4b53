add_library(r2d_synth synth_log.cpp)
target_include_directories(r2d_synth PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(r2d_synth PRIVATE ${R2D_WARNINGS})
target_link_libraries(r2d_synth PUBLIC r2d_io r2d::opencv_imgcodecs)

add_executable(r2d-logtool logtool_main.cpp)
target_compile_options(r2d-logtool PRIVATE ${R2D_WARNINGS})
target_link_libraries(r2d-logtool PRIVATE r2d_synth r2d_eval PkgConfig::LCM)

# r2d-spy: lcm-spy with the r2d types on its class path.
if(R2D_LCM_JAR)
  configure_file(r2d-spy.in ${CMAKE_BINARY_DIR}/r2d-spy @ONLY
                 FILE_PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE GROUP_READ
                                  GROUP_EXECUTE WORLD_READ WORLD_EXECUTE)
endif()

# The terrain simulator (r2d-sim) and its library.
add_library(r2d_sim
  sim/appearance.cpp
  sim/color_renderer.cpp
  sim/contact_solver.cpp
  sim/deformation.cpp
  sim/depth_renderer.cpp
  sim/mesh_import.cpp
  sim/route.cpp
  sim/scenario.cpp
  sim/simulator.cpp
  sim/terrain.cpp
  sim/terrain_gen.cpp
  sim/terrain_io.cpp)
target_include_directories(r2d_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(r2d_sim PRIVATE ${R2D_WARNINGS})
target_link_libraries(r2d_sim PUBLIC r2d_io r2d::opencv_imgcodecs assimp::assimp Threads::Threads)

# Scoring r2d's outputs against simulator truth.
add_library(r2d_eval color_separability.cpp hazard_check.cpp map_accuracy.cpp map_export.cpp
  map_score.cpp)
target_include_directories(r2d_eval PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_include_directories(r2d_eval SYSTEM PUBLIC ${OCTOMAP_INCLUDE_DIRS})
target_compile_options(r2d_eval PRIVATE ${R2D_WARNINGS})
target_link_libraries(r2d_eval PUBLIC r2d_sim PkgConfig::LCM r2d::opencv_imgproc ${OCTOMAP_LIBRARIES})

# The example planner (tools/examples/planner_stub), also built here so that
# the demo can run it live; tools/examples/check.sh builds the same source
# against an installed r2d.
add_executable(planner_stub examples/planner_stub/planner_stub.cpp)
target_compile_options(planner_stub PRIVATE ${R2D_WARNINGS})
target_link_libraries(planner_stub PRIVATE r2d_core r2d_lcmtypes PkgConfig::LCM)

add_executable(r2d-sim sim/sim_main.cpp)
target_compile_options(r2d-sim PRIVATE ${R2D_WARNINGS})
target_link_libraries(r2d-sim PRIVATE r2d_sim PkgConfig::LCM)

# Benchmarks (Google Benchmark); they refuse to report from a Debug build.
if(R2D_BUILD_TESTS AND R2D_BUILD_BENCHMARKS)
  add_executable(bench_mapper bench/bench_mapper.cpp)
  target_compile_options(bench_mapper PRIVATE ${R2D_WARNINGS})
  target_compile_definitions(bench_mapper PRIVATE R2D_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_link_libraries(bench_mapper PRIVATE r2d_sim benchmark::benchmark ${OCTOMAP_LIBRARIES})
  target_include_directories(bench_mapper SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})

  add_executable(bench_rigid bench/bench_rigid.cpp)
  target_compile_options(bench_rigid PRIVATE ${R2D_WARNINGS})
  target_compile_definitions(bench_rigid PRIVATE R2D_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_link_libraries(bench_rigid PRIVATE r2d_sim benchmark::benchmark)

  add_executable(bench_gp bench/bench_gp.cpp)
  target_compile_options(bench_gp PRIVATE ${R2D_WARNINGS})
  target_link_libraries(bench_gp PRIVATE r2d_core benchmark::benchmark)

  # Uses the tests' terrain and small model (tests/support), not their code under test.
  add_executable(bench_onboard bench/bench_onboard.cpp)
  target_compile_options(bench_onboard PRIVATE ${R2D_WARNINGS})
  target_compile_definitions(bench_onboard PRIVATE R2D_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_include_directories(bench_onboard PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  target_link_libraries(bench_onboard PRIVATE r2d_synth r2d_gp r2d_sim benchmark::benchmark)
endif()
