#pragma once

// Runs the real `pedonav` binary (PEDONAV_BINARY) as a user or a script would, for the CLI tests.
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace pedonav::testing {

struct RunResult {
  int exit_code = -1;
  std::string out;
  std::string err;
};

inline std::string read_text(const std::filesystem::path& path) {
  std::ifstream file(path);
  std::stringstream text;
  text << file.rdbuf();
  return text.str();
}

// `pedonav ARGS`, its standard error kept in scratch_dir/stderr.txt while it runs.
inline RunResult run_pedonav(const std::string& args, const std::filesystem::path& scratch_dir) {
  const std::filesystem::path err_path = scratch_dir / "stderr.txt";
  const std::string command = std::string(PEDONAV_BINARY) + " " + args + " 2>" + err_path.string();
  RunResult result;
  FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) return result;
  std::array<char, 4096> buffer{};
  std::size_t n = 0;
  while ((n = fread(buffer.data(), 1, buffer.size(), pipe)) > 0) {
    result.out.append(buffer.data(), n);
  }
  const int status = pclose(pipe);
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  result.err = read_text(err_path);
  return result;
}

}  // namespace pedonav::testing
