#include "storage/open_store.h"

#include "storage/pg_connection.h"

namespace pedonav::storage {

bool is_postgres_uri(std::string_view db) {
  return db.starts_with("postgresql://") || db.starts_with("postgres://");
}

std::unique_ptr<Store> open_store(const std::string& db) {
  return is_postgres_uri(db) ? open_postgres_store(db) : open_sqlite_store(db);
}

std::string describe_db(const std::string& db) {
  return is_postgres_uri(db) ? pg::describe_uri(db) : db;
}

}  // namespace pedonav::storage
