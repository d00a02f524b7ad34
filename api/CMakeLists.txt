add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/openapi_document.cc
  COMMAND ${CMAKE_COMMAND} -DINPUT=${CMAKE_CURRENT_SOURCE_DIR}/openapi.json
          -DOUTPUT=${CMAKE_CURRENT_BINARY_DIR}/openapi_document.cc
          -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_openapi.cmake
  DEPENDS openapi.json embed_openapi.cmake
  COMMENT "Embedding the OpenAPI document")

find_package(ZLIB REQUIRED)
add_library(pedonav_api
  ${CMAKE_CURRENT_BINARY_DIR}/openapi_document.cc
  api_keys.cc
  batch_codec.cc
  http_types.cc
  metrics.cc
  problem.cc
  router.cc
  routes.cc
  session_service.cc
  session_settings.cc
  calibration_json.cc
  csv_importer.cc
  csv_writer.cc
  eval_report.cc
  evaluation.cc
  export_files.cc
  ilc_importer.cc
  import_error.cc
  importers.cc
  ipin_importer.cc
  line_reader.cc
  local_frame.cc
  manifest.cc
  phyphox_importer.cc
  recording.cc
  recording_json.cc
  sample_stream.cc
  sensorlogger_importer.cc
  summary_json.cc
  text_fields.cc
  track_json.cc
  utf8.cc
  zip_reader.cc
)
add_library(pedonav::api ALIAS pedonav_api)
target_link_libraries(pedonav_api
  PUBLIC pedonav::core pedonav::storage nlohmann_json::nlohmann_json
  PRIVATE pedonav::warnings ZLIB::ZLIB)
