# The offline trainer (ground station): experience from logs, kernel and
# hyperparameter fitting (NLopt), evaluation, model files.
add_library(r2d_trainer dataset.cpp experience.cpp fit.cpp kernel_learning.cpp plot.cpp r2d_eval.cpp report.cpp
            rigid_eval.cpp state_table.cpp calibration.cpp train.cpp bootstrap.cpp study.cpp study_report.cpp
            study_score.cpp experience_learning.cpp experience_replay.cpp pipeline.cpp
            planted_signal.cpp tree_learner.cpp)
target_include_directories(r2d_trainer PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(r2d_trainer PRIVATE ${R2D_WARNINGS})
target_link_libraries(r2d_trainer PUBLIC r2d_io r2d_gp r2d::opencv_imgproc r2d::opencv_imgcodecs PkgConfig::LCM NLopt::nlopt
                      r2d::xgboost)

add_executable(r2d-train train_main.cpp)
target_compile_options(r2d-train PRIVATE ${R2D_WARNINGS})
target_link_libraries(r2d-train PRIVATE r2d_trainer)
