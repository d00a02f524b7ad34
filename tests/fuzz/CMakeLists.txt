# libFuzzer targets (the fuzz preset: clang-16, ASan + UBSan). The libraries are built with
# -fsanitize=fuzzer-no-link for coverage; each target links libFuzzer's main. `make fuzz` runs
# them on tests/fuzz/corpus/<target>.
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
foreach(fuzzer IN LISTS pedonav_fuzzers)
  add_executable(${fuzzer} ${fuzzer}.cc)
  target_compile_options(${fuzzer} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(${fuzzer} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(${fuzzer} PRIVATE pedonav::api pedonav::warnings ZLIB::ZLIB)
endforeach()
target_link_libraries(multipart_fuzz PRIVATE pedonav::server)

add_custom_target(fuzzers DEPENDS ${pedonav_fuzzers})
