add_library(pedonav_api
  calibration_json.cc
  csv_importer.cc
  csv_writer.cc
  import_error.cc
  summary_json.cc
)
add_library(pedonav::api ALIAS pedonav_api)
target_link_libraries(pedonav_api
  PUBLIC pedonav::core nlohmann_json::nlohmann_json
  PRIVATE pedonav::warnings)
