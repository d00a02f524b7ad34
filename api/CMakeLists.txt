# api/: the HTTP boundary and nothing else. Requests and responses (no transport types: httplib
# stays in server/), the router and its one map from errors to statuses, problem+json, API keys,
# metrics, the OpenAPI document and the route handlers per resource. May include core/, formats/,
# storage/ and service/; nothing of server/ (tests/layering.cmake).
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/openapi_document.cc
  COMMAND ${CMAKE_COMMAND} -DINPUT=${CMAKE_CURRENT_SOURCE_DIR}/openapi.json
          -DOUTPUT=${CMAKE_CURRENT_BINARY_DIR}/openapi_document.cc -DHEADER=api/routes.h
          -DNAMESPACE=pedonav::api -DFUNCTION=openapi_document
          -P ${PROJECT_SOURCE_DIR}/cmake/embed_text.cmake
  DEPENDS openapi.json ${PROJECT_SOURCE_DIR}/cmake/embed_text.cmake
  COMMENT "Embedding the OpenAPI document")

add_library(pedonav_api
  ${CMAKE_CURRENT_BINARY_DIR}/openapi_document.cc
  api_keys.cc
  device_handlers.cc
  device_json.cc
  event_streams.cc
  handler_support.cc
  http_types.cc
  metrics.cc
  push_handlers.cc
  problem.cc
  read_tickets.cc
  router.cc
  routes.cc
  session_handlers.cc
  session_json.cc
  trajectory_handlers.cc
  upload_handlers.cc
)
add_library(pedonav::api ALIAS pedonav_api)
target_link_libraries(pedonav_api
  PUBLIC pedonav::service pedonav::formats pedonav::core pedonav::storage
         nlohmann_json::nlohmann_json
  PRIVATE pedonav::warnings)
