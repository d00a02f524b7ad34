# server/: the `pedonav` binary. Its subcommands (serve, process, simulate, eval, healthcheck,
# pull), the serve configuration, the cpp-httplib adapter and the connection manager that holds
# its connections, signals. May include every folder above it; cpp-httplib appears only here.
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET GLOBAL cpp-httplib)

add_library(pedonav_server STATIC
  connection_manager.cc
  database_lock.cc
  healthcheck_command.cc
  http_server.cc
  http_url.cc
  pull_command.cc
  pull_sinks.cc
  request_framing.cc
  serve_command.cc
  serve_config.cc
)
add_library(pedonav::server ALIAS pedonav_server)
target_link_libraries(pedonav_server
  PUBLIC pedonav::api pedonav::storage CLI11::CLI11
  PRIVATE PkgConfig::HTTPLIB pedonav::warnings)

add_executable(pedonav
  eval_command.cc
  main.cc
  process_command.cc
  simulate_command.cc
)
target_link_libraries(pedonav PRIVATE pedonav::server pedonav::api pedonav::eval pedonav::core CLI11::CLI11
                      pedonav::warnings)

# `cmake --install`: bin/pedonav and share/pedonav/web, where the binary looks for web/.
install(TARGETS pedonav RUNTIME DESTINATION bin)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/web/ DESTINATION share/pedonav/web)
