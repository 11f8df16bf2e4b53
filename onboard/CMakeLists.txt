# The default configuration, built in (the key report compares against it).
set(R2D_DEFAULT_CONFIG_FILE ${PROJECT_SOURCE_DIR}/config/r2d-default.yaml)
file(READ ${R2D_DEFAULT_CONFIG_FILE} R2D_DEFAULT_CONFIG_TEXT)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${R2D_DEFAULT_CONFIG_FILE})
configure_file(core/default_config_text.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/default_config_text.cpp
               @ONLY)

# Core library: no LCM transport, testable in-process.
add_library(r2d_core
  ${CMAKE_CURRENT_BINARY_DIR}/default_config_text.cpp
  core/camera_model.cpp
  core/config.cpp
  core/config_keys.cpp
  core/document_check.cpp
  core/file_output.cpp
  core/input_validator.cpp
  core/verdict.cpp
  core/kinematics/curvature.cpp
  core/kinematics/dem_kin.cpp
  core/kinematics/kin_gp_ve.cpp
  core/kinematics/rigid_predictor.cpp
  core/kinematics/terrain_descriptors.cpp
  core/kinematics/tip_over.cpp
  core/appearance/appearance_descriptors.cpp
  core/experience/experience_kernel.cpp
  core/experience/appearance_memory.cpp
  core/experience/binary_record.cpp
  core/experience/experience_memory.cpp
  core/experience/experience_residual.cpp
  core/experience_recorder.cpp
  core/rover_experience.cpp
  core/model/kin_gp_ve_file.cpp
  core/gp/conv_kernel.cpp
  core/gp/pitc_evaluator.cpp
  core/model/r2d_bounds.cpp
  core/model/r2d_model.cpp
  core/r2d_tte.cpp
  core/region_map_copy.cpp
  core/traversability_region.cpp
  core/mapping/color_grid.cpp
  core/mapping/color_image.cpp
  core/mapping/depth_image.cpp
  core/mapping/png_rows.cpp
  core/mapping/elevation_grid.cpp
  core/mapping/elevation_mapper.cpp
  core/mapping/frame_aligner.cpp
  core/mapping/pose_buffer.cpp
  core/reject_log.cpp
  core/rocker_bogie.cpp)
target_include_directories(r2d_core PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>
                                           $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/r2d>)
set_target_properties(r2d_core PROPERTIES EXPORT_NAME core)  # installed as r2d::core
target_compile_options(r2d_core PRIVATE ${R2D_WARNINGS})
# The R2D-TTE evaluator's AVX2 path also uses FMA (where the CPU has both):
# let a * b + c contract into one instruction there (everything else is
# built with -ffp-contract=off, top-level CMakeLists.txt). The baseline
# x86-64 build has no FMA, so its portable path is unchanged; on other
# processors the portable path is all there is, and stays unfused.
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  set_source_files_properties(core/gp/pitc_evaluator.cpp PROPERTIES COMPILE_OPTIONS
                              -ffp-contract=fast)
endif()
find_package(ZLIB REQUIRED)
target_link_libraries(r2d_core PUBLIC r2d::opencv_core Eigen3::Eigen ZLIB::ZLIB)

# LCM adapter: decodes wire messages into core views, encodes status.
add_library(r2d_io
  io/color_frame_codec.cpp
  io/depth_frame_codec.cpp
  io/log_reader.cpp
  io/log_writer.cpp
  io/message_decoder.cpp
  io/onboard_process.cpp
  io/refresh_worker.cpp
  io/status_report.cpp
  io/traversability_service.cpp)
target_include_directories(r2d_io PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(r2d_io PRIVATE ${R2D_WARNINGS})
target_link_libraries(r2d_io PUBLIC r2d_core r2d_lcmtypes r2d::opencv_imgcodecs)

add_executable(r2d-onboard app/main.cpp app/live_runner.cpp app/replay_runner.cpp)
target_compile_options(r2d-onboard PRIVATE ${R2D_WARNINGS})
target_link_libraries(r2d-onboard PRIVATE r2d_io PkgConfig::LCM)
target_compile_definitions(r2d-onboard PRIVATE R2D_VERSION="${PROJECT_VERSION}")

# GP training engine (exact, multi-output convolution process, PITC): used
# by the trainer and the tests; OpenMP parallelises its big products.
find_package(OpenMP REQUIRED)
add_library(r2d_gp core/gp/linalg.cpp core/gp/exact_gp.cpp core/gp/conv_mogp.cpp)
target_include_directories(r2d_gp PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(r2d_gp PRIVATE ${R2D_WARNINGS})
target_link_libraries(r2d_gp PUBLIC r2d_core OpenMP::OpenMP_CXX)
