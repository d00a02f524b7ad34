add_executable(pedonav
  main.cc
  process_command.cc
  simulate_command.cc
)
target_link_libraries(pedonav PRIVATE pedonav::api pedonav::core CLI11::CLI11 pedonav::warnings)
