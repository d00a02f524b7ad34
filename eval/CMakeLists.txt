# eval/: accuracy against ground truth. The manifest of recordings with their truth, the error
# metrics (steps, distance, reference positions) and the report `pedonav eval` prints. May include
# core/ and formats/; nothing of storage/, service/, api/ or server/ (tests/layering.cmake).
# manifest.schema.json is the manifest's JSON Schema (docs/manifest.md), embedded for its truth
# fields.
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/manifest_schema.cc
  COMMAND ${CMAKE_COMMAND} -DINPUT=${CMAKE_CURRENT_SOURCE_DIR}/manifest.schema.json
          -DOUTPUT=${CMAKE_CURRENT_BINARY_DIR}/manifest_schema.cc -DHEADER=eval/manifest.h
          -DNAMESPACE=pedonav::eval -DFUNCTION=manifest_schema
          -P ${PROJECT_SOURCE_DIR}/cmake/embed_text.cmake
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/manifest.schema.json
          ${PROJECT_SOURCE_DIR}/cmake/embed_text.cmake
  COMMENT "Embedding the manifest's JSON Schema")

add_library(pedonav_eval
  ${CMAKE_CURRENT_BINARY_DIR}/manifest_schema.cc
  baseline.cc
  cross_validation.cc
  eval_report.cc
  evaluation.cc
  fixes_baseline.cc
  fixes_evaluation.cc
  fixes_protocol.cc
  manifest.cc
)
add_library(pedonav::eval ALIAS pedonav_eval)
target_link_libraries(pedonav_eval
  PUBLIC pedonav::formats pedonav::core
  PRIVATE pedonav::warnings)
