# eval/: accuracy against ground truth. The manifest of recordings with their truth, the error
# metrics (steps, distance, reference positions) and the report `pedonav eval` prints. May include
# core/ and formats/; nothing of storage/, service/, api/ or server/ (tests/layering.cmake).
add_library(pedonav_eval
  baseline.cc
  cross_validation.cc
  eval_report.cc
  evaluation.cc
  manifest.cc
)
add_library(pedonav::eval ALIAS pedonav_eval)
target_link_libraries(pedonav_eval
  PUBLIC pedonav::formats pedonav::core
  PRIVATE pedonav::warnings)
