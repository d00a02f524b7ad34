#pragma once

#include <cstddef>
#include <span>

namespace pedonav::storage {

// The SQLite schema as a list of migrations: element i is the SQL that takes a database from
// PRAGMA user_version i to i + 1, so version 1 is the initial schema. To change the schema, append
// a script; never edit one that has shipped, because files in the field are already past it.
std::span<const char* const> sqlite_migrations();

// The version whose script creates track_chunks: after running it on an older file, the store
// packs the rows of track_points into chunks and drops that table (SQL cannot pack the doubles).
inline constexpr std::size_t kTrackChunksVersion = 4;

}  // namespace pedonav::storage
