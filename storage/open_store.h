#pragma once

#include <memory>
#include <string>
#include <string_view>

#include "storage/store.h"

namespace pedonav::storage {

// True when a --db value is a libpq URI ("postgresql://..." or "postgres://..."); any other value
// is a SQLite file path (or ":memory:").
bool is_postgres_uri(std::string_view db);

// PostgreSQL at a libpq URI (its schema created or migrated on open). Throws StoreError when the
// server cannot be reached or the schema is newer than this build's; the message names the user,
// host, port and database, never the password.
std::unique_ptr<Store> open_postgres_store(const std::string& uri);

// PostgreSQL for a URI, else SQLite at the path.
std::unique_ptr<Store> open_store(const std::string& db);

// The --db value as logs may show it: a URI without its password, a path as given.
std::string describe_db(const std::string& db);

}  // namespace pedonav::storage
