#pragma once
// A SessionService over a SQLite file in a fresh folder (bench_dir), removed when it goes.

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>

#include "bench/bench_dir.h"
#include "service/session_service.h"
#include "storage/store.h"

namespace pedonav::bench {

class BenchService {
 public:
  explicit BenchService(const std::string& name)
      : dir_(fresh(bench_dir(name))),
        store_(storage::open_sqlite_store((dir_ / "bench.db").string())),
        sessions_(std::make_unique<service::SessionService>(
            *store_, service::ServiceLimits{}, [] { return std::int64_t{1'700'000'000'000}; })) {}
  ~BenchService() {
    sessions_.reset();
    store_.reset();
    std::filesystem::remove_all(dir_);
  }
  BenchService(const BenchService&) = delete;
  BenchService& operator=(const BenchService&) = delete;

  service::SessionService& sessions() { return *sessions_; }

 private:
  static std::filesystem::path fresh(const std::filesystem::path& dir) {
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir);
    return dir;
  }

  std::filesystem::path dir_;
  std::unique_ptr<storage::Store> store_;
  std::unique_ptr<service::SessionService> sessions_;
};

}  // namespace pedonav::bench
