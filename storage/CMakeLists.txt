find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBPQ REQUIRED IMPORTED_TARGET GLOBAL libpq)  # Debian's libpq-dev

add_library(pedonav_storage
  open_store.cc
  pg_connection.cc
  postgres_schema.cc
  postgres_store.cc
  sqlite_schema.cc
  sqlite_store.cc
  track_chunk.cc
)
add_library(pedonav::storage ALIAS pedonav_storage)
target_link_libraries(pedonav_storage
  PUBLIC pedonav::core
  PRIVATE SQLite::SQLite3 PkgConfig::LIBPQ pedonav::warnings)
