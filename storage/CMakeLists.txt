add_library(pedonav_storage
  sqlite_schema.cc
  sqlite_store.cc
  track_chunk.cc
)
add_library(pedonav::storage ALIAS pedonav_storage)
target_link_libraries(pedonav_storage
  PUBLIC pedonav::core
  PRIVATE SQLite::SQLite3 pedonav::warnings)
