#pragma once

#include <span>

namespace pedonav::storage {

// The SQLite schema as a list of migrations: element i is the SQL that takes a database from
// PRAGMA user_version i to i + 1, so version 1 is the initial schema. To change the schema, append
// a script; never edit one that has shipped, because files in the field are already past it.
std::span<const char* const> sqlite_migrations();

}  // namespace pedonav::storage
