#pragma once

#include <filesystem>
#include <memory>
#include <optional>
#include <ostream>
#include <string>

#include "storage/store.h"

namespace pedonav::storage::test {

enum class Backend { kSqlite, kPostgres };
inline void PrintTo(Backend backend, std::ostream* out) {
  *out << (backend == Backend::kSqlite ? "sqlite" : "postgresql");
}

// PEDONAV_TEST_POSTGRES names a PostgreSQL server where the tests may create and drop databases,
// as a libpq URI without a database ("postgresql://" takes everything from PGHOST, PGPORT,
// PGUSER and PGPASSWORD, as pg_virtualenv exports them). Unset, the PostgreSQL tests skip with
// this message.
std::optional<std::string> postgres_test_server();
inline constexpr const char* kNoPostgres =
    "PEDONAV_TEST_POSTGRES is not set: no PostgreSQL server to test against (ctest runs these "
    "tests in a throw-away cluster of pg_virtualenv when postgresql-15 is installed)";

// A fresh, empty database of one backend for one test: a file in a directory of its own, or a
// database created on the server; both removed at the end.
class TestDatabase {
 public:
  TestDatabase(Backend backend, const std::string& name);
  ~TestDatabase();
  TestDatabase(const TestDatabase&) = delete;
  TestDatabase& operator=(const TestDatabase&) = delete;

  Backend backend() const { return backend_; }
  // The --db value: the file's path or the database's URI.
  const std::string& db() const { return db_; }
  std::unique_ptr<Store> open() const;
  // The first column of the first row of `sql` as text, through a connection of the test's own.
  std::string query_text(const std::string& sql) const;
  void exec(const std::string& sql) const;
  // PostgreSQL: runs `sql` on the server's maintenance database (to alter or end this one's
  // connections); `name()` is this database's.
  void exec_on_server(const std::string& sql) const;
  const std::string& name() const { return name_; }
  // Makes the database refuse a track chunk starting at `t_ns` with "injected failure", by a
  // trigger, after the batch and steps written before it in the same transaction.
  void refuse_track_chunk_at(std::int64_t t_ns) const;

 private:
  Backend backend_;
  std::filesystem::path dir_;  // SQLite
  std::string admin_uri_;      // PostgreSQL: the server's maintenance database
  std::string name_;           // PostgreSQL: the database
  std::string db_;
};

}  // namespace pedonav::storage::test
