#pragma once

#include <optional>
#include <string>

namespace pedonav::server {

// Makes one `pedonav serve` the only process serving a SQLite database: an exclusive flock(2) on
// `<db>.lock`, which holds the holder's pid (a PostgreSQL URI takes no lock: replicas share it).
// Sessions live in the serving process's memory as well as in the file, so a second server on the
// same file would split one session's batches between two pipelines. The kernel drops the lock when
// the process ends, however it ends (kill -9 included): a stale lock file is harmless.
class DatabaseLock {
 public:
  // The lock, or nullopt with `error` naming the holder ("... is in use by pid 1234 ...").
  static std::optional<DatabaseLock> acquire(const std::string& db_path, std::string& error);

  DatabaseLock(DatabaseLock&& other) noexcept;
  DatabaseLock& operator=(DatabaseLock&&) = delete;
  DatabaseLock(const DatabaseLock&) = delete;
  DatabaseLock& operator=(const DatabaseLock&) = delete;
  ~DatabaseLock();

 private:
  explicit DatabaseLock(int fd) : fd_(fd) {}
  int fd_ = -1;
};

}  // namespace pedonav::server
