find_package(GTest REQUIRED)
include(GoogleTest)

add_executable(core_tests
  core/calibration_test.cc
  core/smoother_test.cc
  core/stream_merger_test.cc
  core/attitude_test.cc
  core/ins_test.cc
  core/step_detector_test.cc
  core/adaptive_step_detector_test.cc
  core/pipeline_test.cc
  core/walk_detection_test.cc
  core/simulator_test.cc
  core/fix_estimator_test.cc
)
target_link_libraries(core_tests PRIVATE pedonav::core pedonav::warnings GTest::gtest_main)
gtest_discover_tests(core_tests DISCOVERY_TIMEOUT 60)

find_package(ZLIB REQUIRED)  # tests/formats/test_files.h writes ZIP archives
add_executable(formats_tests
  formats/batch_codec_test.cc
  formats/csv_importer_test.cc
  formats/ilc_importer_test.cc
  formats/importers_test.cc
  formats/ipin_importer_test.cc
  formats/line_reader_test.cc
  formats/local_frame_test.cc
  formats/phyphox_importer_test.cc
  formats/phyphox_remote_test.cc
  formats/plausibility_test.cc
  formats/sample_stream_test.cc
  formats/sensorlogger_importer_test.cc
  formats/sensorlogger_push_test.cc
  formats/summary_json_test.cc
  formats/text_fields_test.cc
  formats/track_json_test.cc
  formats/zip_reader_test.cc
)
target_link_libraries(formats_tests PRIVATE pedonav::formats pedonav::warnings GTest::gtest_main
                      ZLIB::ZLIB)
gtest_discover_tests(formats_tests DISCOVERY_TIMEOUT 60)

add_executable(eval_tests
  eval/baseline_test.cc
  eval/cross_validation_test.cc
  eval/eval_report_test.cc
  eval/evaluation_test.cc
  eval/fixes_test.cc
  eval/manifest_test.cc
)
target_link_libraries(eval_tests PRIVATE pedonav::eval pedonav::warnings GTest::gtest_main
                      ZLIB::ZLIB)
target_compile_definitions(eval_tests PRIVATE
                           PEDONAV_MANIFEST_FIXTURES="${CMAKE_CURRENT_SOURCE_DIR}/eval/manifests")
gtest_discover_tests(eval_tests DISCOVERY_TIMEOUT 60)

add_executable(api_tests
  api/documented_statuses_test.cc
  api/event_reset_test.cc
  api/events_ticket_test.cc
  api/push_test.cc
  api/read_tickets_test.cc
  api/router_test.cc
  api/routes_test.cc
  api/store_failure_test.cc
)
# SQLite::SQLite3: store_failure_test.cc and documented_statuses_test.cc plant failures through a
# second connection.
target_link_libraries(api_tests PRIVATE pedonav::api pedonav::warnings GTest::gtest_main ZLIB::ZLIB
                      SQLite::SQLite3)
gtest_discover_tests(api_tests DISCOVERY_TIMEOUT 60)

add_executable(service_tests
  service/device_profiles_test.cc
  service/seq_ranges_test.cc
  service/session_ingest_property_test.cc
  service/session_ingest_rules_test.cc
  service/session_result_json_test.cc
  service/session_step_window_test.cc
  service/session_unload_test.cc
)
# SQLite::SQLite3: tests/service/session_ingest_rules_test.cc plants a failure mid-upload,
# session_step_window_test.cc changes a stored step behind the service.
target_link_libraries(service_tests PRIVATE pedonav::service pedonav::warnings GTest::gtest_main
                      SQLite::SQLite3)
gtest_discover_tests(service_tests DISCOVERY_TIMEOUT 60)

add_executable(storage_tests
  storage/postgres_store_test.cc
  storage/sqlite_disk_failure_test.cc
  storage/sqlite_store_test.cc
  storage/store_test.cc
  storage/test_database.cc
  storage/track_chunk_test.cc
)
target_link_libraries(storage_tests PRIVATE pedonav::storage SQLite::SQLite3 PkgConfig::LIBPQ
                      pedonav::warnings GTest::gtest_main)
gtest_discover_tests(storage_tests DISCOVERY_TIMEOUT 60)
# The PostgreSQL variants (skipped above without a server) against a throw-away cluster that
# pg_virtualenv (Debian's postgresql-common) creates, also as root, and removes after.
find_program(PG_VIRTUALENV pg_virtualenv)
if(PG_VIRTUALENV)
  add_test(NAME storage_tests_on_postgresql
           COMMAND ${PG_VIRTUALENV} -t -- env PEDONAV_TEST_POSTGRES=postgresql://
                   $<TARGET_FILE:storage_tests> --gtest_filter=*Postgres*)
else()
  add_test(NAME storage_tests_on_postgresql
           COMMAND sh -c "echo 'pg_virtualenv not found: install postgresql-15'; exit 77")
  set_tests_properties(storage_tests_on_postgresql PROPERTIES SKIP_RETURN_CODE 77)
endif()

find_package(nlohmann_json 3.11 REQUIRED)
add_executable(cli_tests cli/cli_test.cc cli/eval_test.cc)
target_link_libraries(cli_tests PRIVATE nlohmann_json::nlohmann_json pedonav::warnings GTest::gtest_main)
target_compile_definitions(cli_tests PRIVATE PEDONAV_BINARY="$<TARGET_FILE:pedonav>")
add_dependencies(cli_tests pedonav)
gtest_discover_tests(cli_tests DISCOVERY_TIMEOUT 60)

# Layers: each folder includes only the ones below it (core, formats, eval, storage, service, api,
# server), httplib only in server/, sqlite3 only in storage/.
add_test(NAME layering COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
         -P ${CMAKE_CURRENT_SOURCE_DIR}/layering.cmake)
add_test(NAME layering_catches_a_violation
         COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/layering_violation
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/layering.cmake)
set_tests_properties(layering_catches_a_violation PROPERTIES
                     PASS_REGULAR_EXPRESSION "layering violations:.*reads_http\\.h")

find_package(ZLIB REQUIRED)
add_executable(server_tests
  server/connection_test.cc
  server/healthcheck_test.cc
  server/process_test.cc
  server/pull_test.cc
  server/serve_config_test.cc
  server/server_test.cc
)
target_compile_definitions(server_tests PRIVATE PEDONAV_BINARY="$<TARGET_FILE:pedonav>")
add_dependencies(server_tests pedonav)
find_package(OpenSSL REQUIRED)  # tests/server/self_signed_cert.h makes the TLS test's certificate
target_link_libraries(server_tests PRIVATE pedonav::server PkgConfig::HTTPLIB ZLIB::ZLIB
                      OpenSSL::SSL OpenSSL::Crypto pedonav::warnings GTest::gtest_main)
gtest_discover_tests(server_tests DISCOVERY_TIMEOUT 60)

# Tests run by node (Debian's nodejs; npm packages installed by `make test`). Without node each
# one fails saying so, never passes silently.
find_program(NODE_EXECUTABLE node)
function(add_node_test name)
  if(NODE_EXECUTABLE)
    add_test(NAME ${name} COMMAND ${NODE_EXECUTABLE} ${ARGN})
  else()
    add_test(NAME ${name} COMMAND ${CMAKE_COMMAND} -E echo "node not found: install nodejs")
    set_tests_properties(${name} PROPERTIES WILL_FAIL TRUE)
  endif()
endfunction()

# The OpenAPI document against the official 3.1 schema.
add_node_test(openapi_schema ${CMAKE_CURRENT_SOURCE_DIR}/openapi/validate.mjs
              ${PROJECT_SOURCE_DIR}/api/openapi.json)

# Every response of the route tests against the OpenAPI document: api_tests run once more with
# PEDONAV_RESPONSE_LOG (tests/api/service_fixture.h), then the log is validated.
set(RESPONSE_LOG ${CMAKE_CURRENT_BINARY_DIR}/api_responses.jsonl)
add_test(NAME openapi_responses_record
         COMMAND sh -c "rm -f '${RESPONSE_LOG}' && exec env PEDONAV_RESPONSE_LOG='${RESPONSE_LOG}' \
                        '$<TARGET_FILE:api_tests>' --gtest_brief=1")
set_tests_properties(openapi_responses_record PROPERTIES FIXTURES_SETUP api_responses)
add_node_test(openapi_responses ${CMAKE_CURRENT_SOURCE_DIR}/openapi/validate_responses.mjs
              ${PROJECT_SOURCE_DIR}/api/openapi.json ${RESPONSE_LOG})
set_tests_properties(openapi_responses PROPERTIES FIXTURES_REQUIRED api_responses)

# The web pages' pure functions (plot scales, samples and batches, heading unwrapping).
add_node_test(web_unit --test ${CMAKE_CURRENT_SOURCE_DIR}/web/)

# The API reference's table of statuses (docs/api.md) lists every error status of the OpenAPI
# document.
add_node_test(readme_statuses ${CMAKE_CURRENT_SOURCE_DIR}/openapi/readme_statuses.mjs
              ${PROJECT_SOURCE_DIR}/api/openapi.json ${PROJECT_SOURCE_DIR}/docs/api.md)

# The README stays a front page (at most 250 lines) and every relative link of it, of docs/ and of
# deploy/README.md resolves, to the heading too.
file(GLOB DOCS_PAGES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/docs/*.md)
add_node_test(docs_links ${CMAKE_CURRENT_SOURCE_DIR}/docs/links.mjs --max-lines 250
              ${PROJECT_SOURCE_DIR}/README.md ${DOCS_PAGES} ${PROJECT_SOURCE_DIR}/deploy/README.md)

# eval/manifest.schema.json compiles as JSON Schema 2020-12 and agrees with the fixtures (and with
# ../shared/data/manifest.json where that folder exists); eval_tests read the same fixtures.
set(MANIFESTS ${CMAKE_CURRENT_SOURCE_DIR}/eval/manifests)
set(SHARED_MANIFEST ${PROJECT_SOURCE_DIR}/../shared/data/manifest.json)
if(NOT EXISTS ${SHARED_MANIFEST})
  set(SHARED_MANIFEST "")
endif()
add_node_test(manifest_schema ${CMAKE_CURRENT_SOURCE_DIR}/openapi/validate_manifest.mjs
              ${PROJECT_SOURCE_DIR}/eval/manifest.schema.json
              --good ${MANIFESTS}/good.json ${SHARED_MANIFEST}
              --bad ${MANIFESTS}/unknown_truth_key.json ${MANIFESTS}/wrong_files.json)

# The dashboard and the recorder page in headless Chromium (Debian's chromium, npm playwright-core)
# against the real `pedonav serve`; screenshots in browser-artifacts/.
add_node_test(browser ${CMAKE_CURRENT_SOURCE_DIR}/browser/browser.test.mjs
              --pedonav $<TARGET_FILE:pedonav> --web ${PROJECT_SOURCE_DIR}/web
              --artifacts ${PROJECT_BINARY_DIR}/browser-artifacts)
set_tests_properties(browser PROPERTIES TIMEOUT 300)

# The adversarial corpus against the real `pedonav serve` over raw sockets (issue 10).
add_executable(adversarial_tests server/adversarial_test.cc)
target_compile_definitions(adversarial_tests PRIVATE PEDONAV_BINARY="$<TARGET_FILE:pedonav>")
add_dependencies(adversarial_tests pedonav)
target_link_libraries(adversarial_tests PRIVATE pedonav::api nlohmann_json::nlohmann_json
                      ZLIB::ZLIB pedonav::warnings GTest::gtest_main)
gtest_discover_tests(adversarial_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 1200)

# Each fuzz target's seed corpus and saved findings (tests/fuzz/regressions), replayed once by a
# plain build of the target (tests/fuzz/CMakeLists.txt); the fuzz preset builds libFuzzer ones.
if(NOT PEDONAV_BUILD_FUZZERS)
  add_subdirectory(fuzz)
endif()
