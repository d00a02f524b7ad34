find_package(GTest REQUIRED)
include(GoogleTest)

add_executable(core_tests
  core/calibration_test.cc
  core/smoother_test.cc
  core/stream_merger_test.cc
  core/attitude_test.cc
  core/ins_test.cc
  core/step_detector_test.cc
  core/pipeline_test.cc
  core/simulator_test.cc
)
target_link_libraries(core_tests PRIVATE pedonav::core pedonav::warnings GTest::gtest_main)
gtest_discover_tests(core_tests DISCOVERY_TIMEOUT 60)

add_executable(api_tests
  api/csv_importer_test.cc
)
target_link_libraries(api_tests PRIVATE pedonav::api pedonav::warnings GTest::gtest_main)
gtest_discover_tests(api_tests DISCOVERY_TIMEOUT 60)

find_package(nlohmann_json 3.11 REQUIRED)
add_executable(cli_tests cli/cli_test.cc)
target_link_libraries(cli_tests PRIVATE nlohmann_json::nlohmann_json pedonav::warnings GTest::gtest_main)
target_compile_definitions(cli_tests PRIVATE PEDONAV_BINARY="$<TARGET_FILE:pedonav>")
add_dependencies(cli_tests pedonav)
gtest_discover_tests(cli_tests DISCOVERY_TIMEOUT 60)

# Layers: core includes nothing above it, httplib only in server/, sqlite3 only in storage/.
add_test(NAME layering COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
         -P ${CMAKE_CURRENT_SOURCE_DIR}/layering.cmake)
