# The fuzz targets, built two ways from the same sources:
# - with PEDONAV_BUILD_FUZZERS (the fuzz preset: clang-16, ASan + UBSan), libFuzzer targets: the
#   libraries are built with -fsanitize=fuzzer-no-link for coverage; each target links libFuzzer's
#   main. `make fuzz` (scripts/run-fuzzers.sh) runs them on tests/fuzz/corpus/<target>.
# - otherwise (added by tests/CMakeLists.txt), <target>_replay: the target with a plain main
#   (replay_main.cc) that ctest runs once on every file of its seed corpus and of its saved
#   findings, tests/fuzz/regressions/<name>, so `make test` replays them too.
find_package(ZLIB REQUIRED)  # tests/fuzz/fuzz_files.h writes ZIP archives

set(pedonav_fuzzers
  batch_fuzz
  csv_fuzz
  ilc_fuzz
  ipin_fuzz
  multipart_fuzz
  phyphox_fuzz
  phyphox_remote_fuzz
  router_fuzz
  sensorlogger_folder_fuzz
  sensorlogger_push_fuzz
  sensorlogger_zip_fuzz
  zip_fuzz
)
if(PEDONAV_BUILD_FUZZERS)
  foreach(fuzzer IN LISTS pedonav_fuzzers)
    add_executable(${fuzzer} ${fuzzer}.cc)
    target_compile_options(${fuzzer} PRIVATE -fsanitize=fuzzer,address,undefined)
    target_link_options(${fuzzer} PRIVATE -fsanitize=fuzzer,address,undefined)
    target_link_libraries(${fuzzer} PRIVATE pedonav::api pedonav::warnings ZLIB::ZLIB)
  endforeach()
  target_link_libraries(multipart_fuzz PRIVATE pedonav::server)
  add_custom_target(fuzzers DEPENDS ${pedonav_fuzzers})
else()
  foreach(fuzzer IN LISTS pedonav_fuzzers)
    string(REGEX REPLACE "_fuzz$" "" name ${fuzzer})
    add_executable(${fuzzer}_replay ${fuzzer}.cc replay_main.cc)
    target_link_libraries(${fuzzer}_replay PRIVATE pedonav::api pedonav::warnings ZLIB::ZLIB)
    set(inputs ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
    if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
      list(APPEND inputs ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
    endif()
    add_test(NAME fuzz_replay_${name} COMMAND ${fuzzer}_replay ${inputs})
  endforeach()
  target_link_libraries(multipart_fuzz_replay PRIVATE pedonav::server)
endif()
