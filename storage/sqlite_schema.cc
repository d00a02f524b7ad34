#include "storage/sqlite_schema.h"

#include <array>

namespace pedonav::storage {
namespace {

// Version 1.
//
// The workload: every accepted client batch (~200 samples) writes one batch row with its raw
// payload (~7 KB), a few step rows, ~10 track point rows and rewrites its session's summary, in one
// transaction, thousands of times per second. Reads fetch one session's steps or track after an
// index or time, or all its batches in seq order to replay it.
//
// Sessions are found by their public text id and listed per owner, newest first. The other tables
// refer to a session by its integer `sid`, which keeps their keys short: a 36-character id would
// add about 40 % to every track point row.
//
// Batches are a rowid table, not WITHOUT ROWID: a payload is larger than a b-tree page and spills
// to overflow pages either way, and in a rowid table the rows are appended at the end of the table
// in arrival order while the (session, seq) index that finds them stays small.
//
// Steps and track points are small, fixed-size rows that are always read by session and then
// index or time, so they are stored clustered on that key (WITHOUT ROWID): a page of a session's
// track is one b-tree leaf and no second lookup. Their REAL columns allow NULL because SQLite
// stores a NaN as NULL; the store reads NULL back as NaN.
//
// STRICT makes SQLite reject a value of the wrong type instead of converting it silently.
// Children go with their session by ON DELETE CASCADE (the connection sets foreign_keys=ON).
constexpr const char* kVersion1 = R"sql(
CREATE TABLE sessions (
  sid INTEGER PRIMARY KEY,
  id TEXT NOT NULL UNIQUE,
  owner TEXT NOT NULL,
  device_id TEXT NOT NULL,
  name TEXT NOT NULL,
  created_at_ms INTEGER NOT NULL,
  settings_json TEXT NOT NULL,
  summary_json TEXT NOT NULL,
  batch_count INTEGER NOT NULL DEFAULT 0,
  sample_count INTEGER NOT NULL DEFAULT 0,
  max_seq INTEGER NOT NULL DEFAULT -1
) STRICT;
CREATE INDEX sessions_by_owner ON sessions (owner, created_at_ms, id);

CREATE TABLE batches (
  session INTEGER NOT NULL REFERENCES sessions (sid) ON DELETE CASCADE,
  seq INTEGER NOT NULL,
  sample_count INTEGER NOT NULL,
  received_at_ms INTEGER NOT NULL,
  payload BLOB NOT NULL,
  PRIMARY KEY (session, seq)
) STRICT;

CREATE TABLE steps (
  session INTEGER NOT NULL REFERENCES sessions (sid) ON DELETE CASCADE,
  step_index INTEGER NOT NULL,
  t_ns INTEGER NOT NULL,
  length_m REAL,
  heading_rad REAL,
  x_m REAL,
  y_m REAL,
  PRIMARY KEY (session, step_index)
) STRICT, WITHOUT ROWID;

CREATE TABLE track_points (
  session INTEGER NOT NULL REFERENCES sessions (sid) ON DELETE CASCADE,
  t_ns INTEGER NOT NULL,
  heading_rad REAL,
  x_m REAL,
  y_m REAL,
  ins_x_m REAL,
  ins_y_m REAL,
  ins_z_m REAL,
  ins_vx_mps REAL,
  ins_vy_mps REAL,
  ins_vz_mps REAL,
  accel_magnitude_mps2 REAL,
  PRIMARY KEY (session, t_ns)
) STRICT, WITHOUT ROWID;

CREATE TABLE devices (
  owner TEXT NOT NULL,
  device_id TEXT NOT NULL,
  step_length_m REAL,
  calibration_json TEXT NOT NULL,
  updated_at_ms INTEGER NOT NULL,
  PRIMARY KEY (owner, device_id)
) STRICT, WITHOUT ROWID;
)sql";

// Version 2: session ids are scoped to their owner. The API keeps a session of a non-empty owner
// under "owner~id" ('~' is never in a client's session id), so the ids stored before are renamed;
// a session created without keys (owner "") keeps its id.
constexpr const char* kVersion2 = R"sql(
UPDATE sessions SET id = owner || '~' || id WHERE owner <> '';
)sql";

// Version 3: push tokens, the secrets phone apps put in a URL (Sensor Logger's HTTP push). Only a
// token's SHA-256 is stored; `id` names it in the API. A revoked token keeps its row.
constexpr const char* kVersion3 = R"sql(
CREATE TABLE push_tokens (
  id TEXT PRIMARY KEY,
  owner TEXT NOT NULL,
  app TEXT NOT NULL,
  label TEXT NOT NULL,
  token_sha256 TEXT NOT NULL UNIQUE,
  created_at_ms INTEGER NOT NULL,
  revoked_at_ms INTEGER
) STRICT;
CREATE INDEX push_tokens_by_owner ON push_tokens (owner, created_at_ms);
)sql";

// Version 4: a batch's track points in one row (storage/track_chunk.h) instead of a row each, in
// a rowid table like batches. Clustered by session, every batch rewrote a leaf of its own session
// (and split it every few batches); appended in arrival order, the chunks of a group commit share
// the table's last pages, and only the small (session, first_t_ns) index entries land per
// session. Measured with 64 connections posting back to back: 25 % more batches per second. A
// chunk holds the points of one write, in time order, and chunks never overlap, so the chunk
// holding a time is the last one starting at or before it. After this script the store moves the
// version 3 rows into chunks (kTrackChunksVersion) and drops track_points.
constexpr const char* kVersion4 = R"sql(
CREATE TABLE track_chunks (
  session INTEGER NOT NULL REFERENCES sessions (sid) ON DELETE CASCADE,
  first_t_ns INTEGER NOT NULL,
  points BLOB NOT NULL
) STRICT;
CREATE UNIQUE INDEX track_chunks_by_time ON track_chunks (session, first_t_ns);
)sql";

// Version 5: a session's steps are written a few batches at a time (service/session_ingest.cc):
// each write of them rewrote a b-tree leaf of the session's own, one page of the ~6 a batch
// dirtied. `steps_behind` counts the session's latest steps that have no row yet; it is written
// with every batch, and a session loaded with steps behind (after a crash) writes them from its
// replay before its steps are read.
constexpr const char* kVersion5 = R"sql(
ALTER TABLE sessions ADD COLUMN steps_behind INTEGER NOT NULL DEFAULT 0;
)sql";

// Version 6: the recording each push token's device is sending (service/push_service.h), so that
// after a restart the recordings still open are ended when they fall silent, their held samples
// processed. A row is written when a device starts a recording, not per message.
constexpr const char* kVersion6 = R"sql(
CREATE TABLE push_recordings (
  token_id TEXT NOT NULL,
  device_id TEXT NOT NULL,
  owner TEXT NOT NULL,
  session_id TEXT NOT NULL,
  first_t_ns INTEGER,
  PRIMARY KEY (token_id, device_id)
) STRICT, WITHOUT ROWID;
)sql";

constexpr std::array kMigrations = {kVersion1, kVersion2, kVersion3,
                                    kVersion4, kVersion5, kVersion6};

}  // namespace

std::span<const char* const> sqlite_migrations() { return kMigrations; }

}  // namespace pedonav::storage
