#pragma once

#include <span>

namespace pedonav::storage {

// The PostgreSQL schema as a list of migrations: element i is the SQL that takes a database from
// schema_version i to i + 1 (version 0: no pedonav tables). To change the schema, append a script;
// never edit one that has shipped.
std::span<const char* const> postgres_migrations();

}  // namespace pedonav::storage
