include(GoogleTest)

# Emulated runs (tools/cross-arm64.sh: qemu-user) are several times slower.
set(R2D_TEST_TIMEOUT_SCALE 1 CACHE STRING "Factor on every test's time limit")
math(EXPR R2D_TEST_TIMEOUT "120 * ${R2D_TEST_TIMEOUT_SCALE}")
math(EXPR R2D_LONG_TEST_TIMEOUT "900 * ${R2D_TEST_TIMEOUT_SCALE}")

add_library(r2d_test_support STATIC
  support/scenario.cpp
  support/status_log.cpp
  support/subprocess.cpp)
target_include_directories(r2d_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(r2d_test_support PUBLIC R2D_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(r2d_test_support PUBLIC r2d_io r2d::opencv_imgcodecs PkgConfig::LCM)

# name: test executable; sources follow. Tests whose name ends in
# UnderCpuContention keep every core busy on purpose: they run alone.
function(r2d_test name)
  add_executable(${name} ${ARGN})
  target_compile_options(${name} PRIVATE ${R2D_WARNINGS})
  target_link_libraries(${name} PRIVATE r2d_test_support GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE R2D_ONBOARD_BIN="$<TARGET_FILE:r2d-onboard>"
                                             R2D_SIM_BIN="$<TARGET_FILE:r2d-sim>")
  add_dependencies(${name} r2d-onboard r2d-sim)
  # Labelled by executable, so that a run can pick suites (ctest -L).
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST DISCOVERY_TIMEOUT 60
                       TEST_FILTER "-*UnderCpuContention"
                       PROPERTIES TIMEOUT ${R2D_TEST_TIMEOUT} LABELS ${name})
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST DISCOVERY_TIMEOUT 60
                       TEST_FILTER "*UnderCpuContention"
                       PROPERTIES TIMEOUT ${R2D_TEST_TIMEOUT} LABELS ${name} RUN_SERIAL TRUE)
endfunction()

r2d_test(test_lcmtypes test_lcmtypes.cpp)
r2d_test(test_config test_config.cpp)
r2d_test(test_input_validator test_input_validator.cpp)
r2d_test(test_onboard_process test_onboard_process.cpp support/alloc_counter.cpp)
r2d_test(test_replay test_replay.cpp)
target_compile_definitions(test_replay PRIVATE R2D_PROJECT_VERSION="${PROJECT_VERSION}")
r2d_test(test_log_reader test_log_reader.cpp)
r2d_test(test_live_lcm test_live_lcm.cpp)
target_link_libraries(test_live_lcm PRIVATE r2d_gp)
r2d_test(test_live_flood test_live_flood.cpp)
target_link_libraries(test_live_flood PRIVATE r2d_synth)

r2d_test(test_sim_contact test_sim_contact.cpp)
target_link_libraries(test_sim_contact PRIVATE r2d_sim)
r2d_test(test_sim_physics test_sim_physics.cpp)
target_link_libraries(test_sim_physics PRIVATE r2d_sim)
r2d_test(test_sim_appearance test_sim_appearance.cpp)
target_link_libraries(test_sim_appearance PRIVATE r2d_sim)
# The tiny simulated log several tests read, made once per ctest run.
set(R2D_TEST_DATA_DIR ${CMAKE_BINARY_DIR}/test-data)
file(MAKE_DIRECTORY ${R2D_TEST_DATA_DIR})
add_test(NAME sim_tiny_log
         COMMAND r2d-sim --scenario tiny --seed 3 --out ${R2D_TEST_DATA_DIR}/tiny.log
                 --config ${PROJECT_SOURCE_DIR}/config/r2d-default.yaml --threads 2 --quiet --force)
set_tests_properties(sim_tiny_log PROPERTIES FIXTURES_SETUP tiny_log TIMEOUT ${R2D_LONG_TEST_TIMEOUT})

# Fault injection on every writer, with the real programs (strace injects
# SIGKILL; a private mount namespace gives a full and a read-only tmpfs).
set(_fault_opts)
if(R2D_SANITIZE)
  set(_fault_opts --quick)  # the kill at the first rename only: the sanitized programs are slow
endif()
add_test(NAME fault_injection
         COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/fault_injection.py --build ${CMAKE_BINARY_DIR}
                 --tiny ${R2D_TEST_DATA_DIR}/tiny.log ${_fault_opts})
# COST: the longest runs first, so that a parallel ctest in a clean build
# tree (no timing history: CI) does not end with one of them running alone.
set_tests_properties(fault_injection PROPERTIES FIXTURES_REQUIRED tiny_log TIMEOUT 1200
                     SKIP_RETURN_CODE 77 COST 10000)

add_executable(test_sim_logs test_sim_logs.cpp support/alloc_counter.cpp)
target_compile_options(test_sim_logs PRIVATE ${R2D_WARNINGS})
target_link_libraries(test_sim_logs PRIVATE r2d_test_support r2d_eval r2d_trainer GTest::gtest_main)
target_compile_definitions(test_sim_logs PRIVATE R2D_ONBOARD_BIN="$<TARGET_FILE:r2d-onboard>"
                                                 R2D_SIM_BIN="$<TARGET_FILE:r2d-sim>"
                                                 R2D_TRAIN_BIN="$<TARGET_FILE:r2d-train>"
                                                 R2D_TEST_DATA_DIR="${R2D_TEST_DATA_DIR}"
                                                 R2D_BINARY_DIR="${CMAKE_BINARY_DIR}")
add_dependencies(test_sim_logs r2d-onboard r2d-sim r2d-train)
gtest_discover_tests(test_sim_logs DISCOVERY_MODE PRE_TEST DISCOVERY_TIMEOUT 60
                     PROPERTIES TIMEOUT ${R2D_LONG_TEST_TIMEOUT} FIXTURES_REQUIRED tiny_log
                                LABELS test_sim_logs COST 1000)

# The Java jar for lcm-spy, checked against messages encoded in C++.
if(R2D_LCM_JAR)
  set(_jclasses ${CMAKE_CURRENT_BINARY_DIR}/java-classes)
  add_custom_command(
    OUTPUT ${_jclasses}/DecodeLog.class
    COMMAND ${CMAKE_COMMAND} -E make_directory ${_jclasses}
    COMMAND ${Java_JAVAC_EXECUTABLE} -nowarn -cp ${LCM_JAR} -d ${_jclasses}
            ${CMAKE_CURRENT_SOURCE_DIR}/java/DecodeLog.java
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/java/DecodeLog.java
    VERBATIM)
  add_custom_target(r2d_java_test_classes ALL DEPENDS ${_jclasses}/DecodeLog.class)
  r2d_test(test_java_types test_java_types.cpp)
  add_dependencies(test_java_types r2d_java_test_classes r2d_lcmtypes_java)
  target_compile_definitions(test_java_types PRIVATE R2D_LCM_JAR_PATH="${LCM_JAR}"
                             R2D_LCM_TYPES_JAR="${R2D_LCM_JAR}" R2D_JAVA_TEST_CLASSES="${_jclasses}")
endif()

r2d_test(test_mapper test_mapper.cpp support/alloc_counter.cpp)
r2d_test(test_color test_color.cpp support/alloc_counter.cpp)
target_link_libraries(test_color PRIVATE r2d_eval r2d_gp)
target_link_libraries(test_mapper PRIVATE r2d_sim)
r2d_test(test_dem_kin test_dem_kin.cpp)
target_link_libraries(test_dem_kin PRIVATE r2d_sim)
r2d_test(test_curvature test_curvature.cpp)
r2d_test(test_tip_over test_tip_over.cpp)
r2d_test(test_verdict test_verdict.cpp)
r2d_test(test_report_plots test_report_plots.cpp)
target_link_libraries(test_report_plots PRIVATE r2d_trainer)
r2d_test(test_hazard_check test_hazard_check.cpp)
target_link_libraries(test_hazard_check PRIVATE r2d_eval r2d_synth)
r2d_test(test_hazard_planner test_hazard_planner.cpp)
target_link_libraries(test_hazard_planner PRIVATE r2d_lcmtypes)
r2d_test(test_kin_gp_ve test_kin_gp_ve.cpp support/alloc_counter.cpp)
r2d_test(test_rigid_predictor test_rigid_predictor.cpp)
target_link_libraries(test_rigid_predictor PRIVATE r2d_sim)
r2d_test(test_kernel_learning test_kernel_learning.cpp)
target_link_libraries(test_kernel_learning PRIVATE r2d_trainer)
r2d_test(test_gp test_gp.cpp support/alloc_counter.cpp)
target_link_libraries(test_gp PRIVATE r2d_gp)
r2d_test(test_r2d_model test_r2d_model.cpp support/alloc_counter.cpp)
target_link_libraries(test_r2d_model PRIVATE r2d_trainer r2d_gp)
r2d_test(test_traversability_region test_traversability_region.cpp support/alloc_counter.cpp)
target_link_libraries(test_traversability_region PRIVATE r2d_sim r2d_gp)
r2d_test(test_traversability_service test_traversability_service.cpp support/alloc_counter.cpp)
target_link_libraries(test_traversability_service PRIVATE r2d_sim r2d_gp)
r2d_test(test_study test_study.cpp)
target_link_libraries(test_study PRIVATE r2d_trainer)
r2d_test(test_learners test_learners.cpp)
target_link_libraries(test_learners PRIVATE r2d_trainer)
r2d_test(test_input_selection test_input_selection.cpp)
target_link_libraries(test_input_selection PRIVATE r2d_trainer)
r2d_test(test_terrain_descriptors test_terrain_descriptors.cpp)
r2d_test(test_appearance_descriptors test_appearance_descriptors.cpp)
r2d_test(test_experience test_experience.cpp support/alloc_counter.cpp)
r2d_test(test_appearance_experience test_appearance_experience.cpp support/alloc_counter.cpp)
target_link_libraries(test_appearance_experience PRIVATE r2d_trainer)
add_subdirectory(fuzz)
