add_library(pedonav_core
  adaptive_step_detector.cc
  attitude.cc
  calibration.cc
  calibration_estimation.cc
  fix_estimator.cc
  fix_filter.cc
  ins.cc
  pipeline.cc
  simulator.cc
  smoother.cc
  so3.cc
  step_detector.cc
  step_positioner.cc
  stream_merger.cc
)
add_library(pedonav::core ALIAS pedonav_core)
target_link_libraries(pedonav_core PUBLIC Eigen3::Eigen PRIVATE pedonav::warnings)
