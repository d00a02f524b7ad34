cmake_minimum_required(VERSION 3.25)
project(pedonav VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(PEDONAV_WERROR "Treat warnings as errors (CI turns this on)" OFF)
option(PEDONAV_BUILD_TESTS "Build the test binaries" ON)
option(PEDONAV_BUILD_BENCHMARKS "Build the Google Benchmark targets" ON)
option(PEDONAV_BUILD_FUZZERS "Build the libFuzzer targets in tests/fuzz (fuzz preset)" OFF)

# Every dependency comes from a Debian bookworm package (scripts/install-deps.sh).
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(SQLite3 REQUIRED)  # CMake's FindSQLite3: SQLite::SQLite3

add_library(pedonav_warnings INTERFACE)
target_compile_options(pedonav_warnings INTERFACE
  -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wsign-conversion -Wold-style-cast
  -Wnon-virtual-dtor -Woverloaded-virtual
  # GCC 12 at -O3 reports impossible overlaps in std::string concatenation (GCC bug 105329).
  $<$<AND:$<CXX_COMPILER_ID:GNU>,$<VERSION_LESS:$<CXX_COMPILER_VERSION>,13>>:-Wno-restrict>
  $<$<BOOL:${PEDONAV_WERROR}>:-Werror>)
add_library(pedonav::warnings ALIAS pedonav_warnings)

include_directories(${PROJECT_SOURCE_DIR})

add_subdirectory(core)
add_subdirectory(formats)
add_subdirectory(eval)
add_subdirectory(storage)
add_subdirectory(service)
add_subdirectory(api)
add_subdirectory(server)

if(PEDONAV_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(PEDONAV_BUILD_FUZZERS)
  add_subdirectory(tests/fuzz)
endif()
if(PEDONAV_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
