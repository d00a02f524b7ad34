# formats/: bytes ⇄ canonical samples. The file-format importers (csv, ilc, ipin, phyphox, Sensor
# Logger ZIP), which read bytes with a display name (source.h: an upload's part as it came), and
# the thin path-based layer over them for the command line (a file read whole, a folder export
# listed); the writers, the batch codec and the JSON codecs of the engine's types. Knows no HTTP,
# no sessions, no database: it may include core/ and nothing else of pedonav (tests/layering.cmake
# checks it).
find_package(ZLIB REQUIRED)
add_library(pedonav_formats
  batch_codec.cc
  calibration_json.cc
  csv_importer.cc
  csv_writer.cc
  export_files.cc
  ilc_importer.cc
  import_error.cc
  importers.cc
  json_depth.cc
  json_members.cc
  ipin_importer.cc
  line_reader.cc
  linear_acceleration.cc
  local_frame.cc
  phyphox_importer.cc
  phyphox_remote.cc
  plausibility.cc
  recording.cc
  recording_json.cc
  sample_stream.cc
  sensorlogger_importer.cc
  sensorlogger_push.cc
  summary_json.cc
  text_fields.cc
  track_json.cc
  utf8.cc
  zip_reader.cc
)
add_library(pedonav::formats ALIAS pedonav_formats)
target_link_libraries(pedonav_formats
  PUBLIC pedonav::core nlohmann_json::nlohmann_json
  PRIVATE pedonav::warnings ZLIB::ZLIB)
