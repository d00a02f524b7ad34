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
