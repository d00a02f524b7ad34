#include "storage/postgres_schema.h"

#include <array>

namespace pedonav::storage {
namespace {

// Version 1: the content of SQLite's version 6 (storage/sqlite_schema.cc explains the workload and
// each table), in PostgreSQL's types.
//
// Text keys that are sorted or compared (ids, owners) use the "C" collation, so that lists come in
// the byte order SQLite gives them whatever the cluster's locale. Doubles are NOT NULL: unlike
// SQLite, PostgreSQL stores a NaN as a NaN. Payloads and track chunks are packed numbers that
// compress poorly (a simulated corridor walk's 33 KB batch: 2 % with lz4, 12 % with gzip -1):
// STORAGE EXTERNAL keeps PostgreSQL from trying to compress each one before it moves it out of line
// (TOAST). A session's name and a push token's label are a client's free text, kept as bytes: a
// text column cannot hold the NUL that JSON carries ("\u0000") and SQLite keeps.
constexpr const char* kVersion1 = R"sql(
CREATE TABLE sessions (
  sid bigint GENERATED ALWAYS AS IDENTITY PRIMARY KEY,
  id text COLLATE "C" NOT NULL UNIQUE,
  owner text COLLATE "C" NOT NULL,
  device_id text NOT NULL,
  name bytea NOT NULL,
  created_at_ms bigint NOT NULL,
  settings_json text NOT NULL,
  summary_json text NOT NULL,
  batch_count bigint NOT NULL DEFAULT 0,
  sample_count bigint NOT NULL DEFAULT 0,
  max_seq bigint NOT NULL DEFAULT -1,
  steps_behind bigint NOT NULL DEFAULT 0
);
CREATE INDEX sessions_by_owner ON sessions (owner, created_at_ms, id);

CREATE TABLE batches (
  session bigint NOT NULL REFERENCES sessions (sid) ON DELETE CASCADE,
  seq bigint NOT NULL,
  sample_count bigint NOT NULL,
  received_at_ms bigint NOT NULL,
  payload bytea NOT NULL,
  PRIMARY KEY (session, seq)
);
ALTER TABLE batches ALTER COLUMN payload SET STORAGE EXTERNAL;

CREATE TABLE steps (
  session bigint NOT NULL REFERENCES sessions (sid) ON DELETE CASCADE,
  step_index bigint NOT NULL,
  t_ns bigint NOT NULL,
  length_m double precision NOT NULL,
  heading_rad double precision NOT NULL,
  x_m double precision NOT NULL,
  y_m double precision NOT NULL,
  PRIMARY KEY (session, step_index)
);

CREATE TABLE track_chunks (
  session bigint NOT NULL REFERENCES sessions (sid) ON DELETE CASCADE,
  first_t_ns bigint NOT NULL,
  points bytea NOT NULL,
  PRIMARY KEY (session, first_t_ns)
);
ALTER TABLE track_chunks ALTER COLUMN points SET STORAGE EXTERNAL;

CREATE TABLE devices (
  owner text COLLATE "C" NOT NULL,
  device_id text COLLATE "C" NOT NULL,
  step_length_m double precision,
  calibration_json text NOT NULL,
  updated_at_ms bigint NOT NULL,
  PRIMARY KEY (owner, device_id)
);

CREATE TABLE push_tokens (
  id text COLLATE "C" PRIMARY KEY,
  owner text COLLATE "C" NOT NULL,
  app text NOT NULL,
  label bytea NOT NULL,
  token_sha256 text COLLATE "C" NOT NULL UNIQUE,
  created_at_ms bigint NOT NULL,
  revoked_at_ms bigint
);
CREATE INDEX push_tokens_by_owner ON push_tokens (owner, created_at_ms);

CREATE TABLE push_recordings (
  token_id text COLLATE "C" NOT NULL,
  device_id text COLLATE "C" NOT NULL,
  owner text NOT NULL,
  session_id text NOT NULL,
  first_t_ns bigint,
  PRIMARY KEY (token_id, device_id)
);
)sql";

constexpr std::array kMigrations = {kVersion1};

}  // namespace

std::span<const char* const> postgres_migrations() { return kMigrations; }

}  // namespace pedonav::storage
