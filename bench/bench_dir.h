#pragma once
// Where a storage benchmark puts its SQLite file: a fresh folder under PEDONAV_BENCH_DIR (use a
// real disk, not tmpfs), default the system temporary directory.

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <string>

namespace pedonav::bench {

inline std::filesystem::path bench_dir(const std::string& name) {
  const char* configured = std::getenv("PEDONAV_BENCH_DIR");
  const std::filesystem::path base = configured != nullptr ? std::filesystem::path(configured)
                                                           : std::filesystem::temp_directory_path();
  return base / (name + "_" + std::to_string(getpid()));
}

}  // namespace pedonav::bench
