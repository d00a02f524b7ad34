find_package(benchmark REQUIRED)
add_executable(pipeline_benchmark pipeline_benchmark.cc)
target_link_libraries(pipeline_benchmark PRIVATE pedonav::core benchmark::benchmark pedonav::warnings)
