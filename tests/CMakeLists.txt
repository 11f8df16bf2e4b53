include(GoogleTest)

add_library(r2d_test_support STATIC
  support/scenario.cpp
  support/status_log.cpp
  support/subprocess.cpp)
target_include_directories(r2d_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(r2d_test_support PUBLIC R2D_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(r2d_test_support PUBLIC r2d_io r2d::opencv_imgcodecs PkgConfig::LCM)

# name: test executable; sources follow
function(r2d_test name)
  add_executable(${name} ${ARGN})
  target_compile_options(${name} PRIVATE ${R2D_WARNINGS})
  target_link_libraries(${name} PRIVATE r2d_test_support GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE R2D_ONBOARD_BIN="$<TARGET_FILE:r2d-onboard>"
                                             R2D_SIM_BIN="$<TARGET_FILE:r2d-sim>")
  add_dependencies(${name} r2d-onboard r2d-sim)
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST DISCOVERY_TIMEOUT 60
                       PROPERTIES TIMEOUT 120)
endfunction()

r2d_test(test_lcmtypes test_lcmtypes.cpp)
r2d_test(test_config test_config.cpp)
r2d_test(test_input_validator test_input_validator.cpp)
r2d_test(test_onboard_process test_onboard_process.cpp support/alloc_counter.cpp)
r2d_test(test_replay test_replay.cpp)
r2d_test(test_live_lcm test_live_lcm.cpp)

r2d_test(test_sim_contact test_sim_contact.cpp)
target_link_libraries(test_sim_contact PRIVATE r2d_sim)
r2d_test(test_sim_physics test_sim_physics.cpp)
target_link_libraries(test_sim_physics PRIVATE r2d_sim)
r2d_test(test_sim_logs test_sim_logs.cpp)
