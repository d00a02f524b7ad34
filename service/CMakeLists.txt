# service/: sessions. Their lifecycle, ingest of batches and uploads through one pipeline per
# session, device profiles, and the limits; results as types, refusals as ServiceError. May include
# core/, formats/ and storage/; nothing of api/ or server/ (tests/layering.cmake).
find_package(OpenSSL REQUIRED COMPONENTS Crypto)  # secrets.cc: random secrets, SHA-256
add_library(pedonav_service
  batch_times.cc
  device_profiles.cc
  push_service.cc
  secrets.cc
  seq_ranges.cc
  session_ingest.cc
  session_result_json.cc
  session_service.cc
  session_settings.cc
  session_signal.cc
)
add_library(pedonav::service ALIAS pedonav_service)
target_link_libraries(pedonav_service
  PUBLIC pedonav::formats pedonav::storage pedonav::core
  PRIVATE pedonav::warnings OpenSSL::Crypto)
