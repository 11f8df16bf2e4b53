# The offline trainer (ground station), grouped by job; includes run
# downward only: data (states read from logs, the dataset, the per-state
# table, planted signals) -> learn (the Kin-GP-VE kernel, the R2D-TTE GP fit
# and its calibration, the reference trees, the experience kernel, the one
# training pipeline) -> eval (scores of one model) -> study (the held-out
# study) and output (the report and the plots both draw with).
add_library(r2d_trainer
            data/log_states.cpp data/dataset.cpp data/state_table.cpp data/planted_signal.cpp
            learn/bounded_minimiser.cpp learn/kernel_learning.cpp learn/fit.cpp learn/input_selection.cpp learn/calibration.cpp learn/train.cpp
            learn/tree_learner.cpp learn/experience_learning.cpp learn/experience_replay.cpp learn/appearance_experience.cpp
            learn/pipeline.cpp
            eval/r2d_eval.cpp eval/rigid_eval.cpp eval/bootstrap.cpp
            study/study.cpp study/study_score.cpp study/study_report.cpp
            output/report.cpp output/plot.cpp output/planned_paths.cpp)
target_include_directories(r2d_trainer PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(r2d_trainer PRIVATE ${R2D_WARNINGS})
# r2d_sim: the true terrain beside a simulated log, for the rigid error split.
target_link_libraries(r2d_trainer PUBLIC r2d_io r2d_gp r2d_sim r2d::opencv_imgproc r2d::opencv_imgcodecs PkgConfig::LCM NLopt::nlopt
                      r2d::xgboost)

add_executable(r2d-train train_main.cpp)
target_compile_options(r2d-train PRIVATE ${R2D_WARNINGS})
target_link_libraries(r2d-train PRIVATE r2d_trainer)
