#include "tests/storage/test_database.h"

#include <gtest/gtest.h>
#include <libpq-fe.h>
#include <sqlite3.h>
#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <memory>

#include "storage/open_store.h"

namespace pedonav::storage::test {
namespace {

struct FinishConnection {
  void operator()(PGconn* connection) const { PQfinish(connection); }
};
struct ClearResult {
  void operator()(PGresult* result) const { PQclear(result); }
};

// The first column of the first row of `sql` (or "" for a command), failing the test on an error.
std::string postgres_query(const std::string& uri, const std::string& sql) {
  const std::unique_ptr<PGconn, FinishConnection> connection(PQconnectdb(uri.c_str()));
  if (PQstatus(connection.get()) != CONNECTION_OK) {
    ADD_FAILURE() << "cannot connect: " << PQerrorMessage(connection.get());
    return "";
  }
  const std::unique_ptr<PGresult, ClearResult> result(PQexec(connection.get(), sql.c_str()));
  const ExecStatusType status = PQresultStatus(result.get());
  if (status != PGRES_TUPLES_OK && status != PGRES_COMMAND_OK) {
    ADD_FAILURE() << sql << ": " << PQerrorMessage(connection.get());
    return "";
  }
  if (status == PGRES_COMMAND_OK || PQntuples(result.get()) == 0) return "";
  return PQgetvalue(result.get(), 0, 0);
}

std::string sqlite_query(const std::string& path, const std::string& sql) {
  sqlite3* db = nullptr;
  EXPECT_EQ(sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READWRITE, nullptr), SQLITE_OK);
  sqlite3_stmt* statement = nullptr;
  std::string value;
  if (sqlite3_prepare_v2(db, sql.c_str(), -1, &statement, nullptr) == SQLITE_OK) {
    const int rc = sqlite3_step(statement);
    if (rc == SQLITE_ROW) {
      const unsigned char* text = sqlite3_column_text(statement, 0);
      if (text != nullptr) value = reinterpret_cast<const char*>(text);
    } else if (rc != SQLITE_DONE) {
      ADD_FAILURE() << sql << ": " << sqlite3_errmsg(db);
    }
  } else {
    ADD_FAILURE() << sql << ": " << sqlite3_errmsg(db);
  }
  sqlite3_finalize(statement);
  sqlite3_close(db);
  return value;
}

}  // namespace

std::optional<std::string> postgres_test_server() {
  const char* server = std::getenv("PEDONAV_TEST_POSTGRES");
  if (server == nullptr || *server == '\0') return std::nullopt;
  return std::string(server);
}

TestDatabase::TestDatabase(Backend backend, const std::string& name) : backend_(backend) {
  static std::atomic<int> count{0};
  const std::string unique = std::to_string(getpid()) + "_" + std::to_string(count++);
  if (backend_ == Backend::kSqlite) {
    dir_ = std::filesystem::temp_directory_path() / ("pedonav_storage_" + name + "_" + unique);
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    db_ = (dir_ / "pedonav.db").string();
    return;
  }
  const std::string server = postgres_test_server().value_or("postgresql://");
  admin_uri_ = server + "/postgres";
  name_ = "pedonav_test_" + unique;
  postgres_query(admin_uri_, "DROP DATABASE IF EXISTS " + name_);
  postgres_query(admin_uri_, "CREATE DATABASE " + name_);
  db_ = server + "/" + name_;
}

TestDatabase::~TestDatabase() {
  if (backend_ == Backend::kSqlite) {
    std::filesystem::remove_all(dir_);
  } else {
    postgres_query(admin_uri_, "DROP DATABASE IF EXISTS " + name_ + " WITH (FORCE)");
  }
}

std::unique_ptr<Store> TestDatabase::open() const { return open_store(db_); }

std::string TestDatabase::query_text(const std::string& sql) const {
  return backend_ == Backend::kSqlite ? sqlite_query(db_, sql) : postgres_query(db_, sql);
}

void TestDatabase::exec(const std::string& sql) const { query_text(sql); }

void TestDatabase::exec_on_server(const std::string& sql) const { postgres_query(admin_uri_, sql); }

void TestDatabase::refuse_track_chunk_at(std::int64_t t_ns) const {
  const std::string t = std::to_string(t_ns);
  if (backend_ == Backend::kSqlite) {
    exec("CREATE TRIGGER refuse BEFORE INSERT ON track_chunks WHEN NEW.first_t_ns = " + t +
         " BEGIN SELECT RAISE(ABORT, 'injected failure'); END");
    return;
  }
  exec(
      "CREATE FUNCTION refuse() RETURNS trigger LANGUAGE plpgsql AS $$ BEGIN IF NEW.first_t_ns = " +
      t + " THEN RAISE EXCEPTION 'injected failure'; END IF; RETURN NEW; END $$");
  exec(
      "CREATE TRIGGER refuse BEFORE INSERT ON track_chunks FOR EACH ROW EXECUTE FUNCTION refuse()");
}

}  // namespace pedonav::storage::test
