// The SQLite Store.
//
// Workload. The service appends client batches (~200 samples, ~7 KB packed) from many HTTP worker
// threads, up to ~10,000 per second in total, each with a few steps, ~10 track points (packed into
// one row, storage/track_chunk.h) and a new session summary; dashboards and clients read a
// session's steps and track meanwhile. Each call is all-or-nothing: a batch is either entirely
// there or not at all.
//
// Durability. The service promises that an acknowledged batch survives a restart, a crash or a
// kill of the process. The database runs in WAL mode with synchronous=NORMAL: a commit appends its
// pages to the WAL file with pwrite(2), which the kernel keeps even when the process dies at the
// next instruction, but does not fsync it (only checkpoints do). So NORMAL loses no committed
// transaction when the process crashes or is killed; after a power loss or kernel panic the last
// transactions before it may be lost, but the file is never corrupted. FULL would fsync the WAL
// on every commit: measured here, 1,300 instead of 3,700 single-batch commits per second. Phones
// keep a batch until it is acknowledged and resend by seq, so the power-loss window costs a resend.
//
// Where the time goes. A commit writes every page it touched to the WAL, with one pwrite(2) for
// each page's frame header and one for the page: about 11 pages for one batch (its b-tree leaf and
// overflow page, the (session, seq) index, the session's steps leaf and track chunk leaf, which
// split every few batches, the session row, the database header), later copied again into the
// database file by a checkpoint. Measured on this VM: ~50 KB reach the disk per 7 KB batch, system
// calls cost ~7 us each and the disk takes ~330 MB/s, which bounds one writer near 7,000 batches
// per second. Two things cut the cost:
//
// Group commit. Writes go through one connection guarded by a mutex, as SQLite allows one writer at
// a time anyway. append_batch calls that arrive while a transaction is being written queue up; the
// next free caller writes the whole queue in one transaction, so the pages the batches share are
// written once. A lone call is its own group: an idle server commits each batch at once. Each call
// still returns only after its own commit, and a failure in a group is retried call by call, so
// every call stays one all-or-nothing unit.
//
// Background checkpoints (class Checkpointer). Copying the WAL back into the database, with its two
// fsyncs, runs on a thread of its own instead of stalling about every hundredth commit. Only the
// short pass that lets the WAL start over runs on the writer (and a full one, should the thread
// fall behind), and the thread leaves it little to copy or sync: 4-14 ms instead of 24-57 ms under
// 64 connections.
//
// Reads use a pool of at most 16 connections, one per concurrent reader: in WAL mode a reader sees
// the last committed snapshot and neither waits for the writer nor blocks it. A connection is used
// by one thread at a time, so connections are opened with SQLITE_OPEN_NOMUTEX and skip SQLite's own
// per-call locking. An in-memory database cannot be shared between connections; there the writer
// connection serves reads too and nothing is checkpointed.
//
// Statements are prepared once per connection on first use and kept (SQLITE_PREPARE_PERSISTENT);
// a use binds, steps, then resets and clears the bindings.
#include <sqlite3.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <deque>
#include <exception>
#include <limits>
#include <memory>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <thread>
#include <type_traits>
#include <unordered_map>
#include <utility>
#include <vector>

#include "storage/sqlite_schema.h"
#include "storage/store.h"
#include "storage/track_chunk.h"

namespace pedonav::storage {
namespace {

// How long a writer waits for another process's write lock (for example the sqlite3 shell) before
// the call fails with "database is locked". Inside this process writers queue on a mutex.
constexpr int kBusyTimeoutMs = 5000;
// Appends written in one transaction at most: bounds the wait of the first call in a group and the
// transaction's size (~64 × 7 KB).
constexpr std::size_t kMaxGroupedAppends = 64;
// The checkpointer copies the WAL into the database once this many frames (~4 KB pages) have been
// appended since its last pass: SQLite's default autocheckpoint, about a hundred batches.
constexpr int kCheckpointFrames = 1000;
// When a pass leaves the WAL at least this long, the writer runs a short pass itself so that the
// WAL is copied completely and the next write restarts it from its beginning (~32 MB). That pass
// stalls the writes for its fsyncs, tens of milliseconds under load: a longer WAL restarts less
// often.
constexpr int kRestartFrames = 8000;
// Should the checkpointer fall behind anyway, the writer checkpoints itself at this length.
constexpr int kMaxWalFrames = 32000;  // ~128 MB
// Before the writer's pass is due, the checkpointer passes again until at most this many frames
// (~1 MB) are left for it, or it has passed this many times (the writes outpace it).
constexpr int kHandoverFrames = 256;
constexpr int kMaxCatchUpPasses = 8;
// A WAL that restarts is truncated to this size, so a burst does not leave a huge file behind.
constexpr const char* kJournalSizeLimit = "PRAGMA journal_size_limit = 67108864";

struct CloseDatabase {
  void operator()(sqlite3* db) const { sqlite3_close_v2(db); }
};
struct FinalizeStatement {
  void operator()(sqlite3_stmt* statement) const { sqlite3_finalize(statement); }
};
using DatabasePtr = std::unique_ptr<sqlite3, CloseDatabase>;
using StatementPtr = std::unique_ptr<sqlite3_stmt, FinalizeStatement>;

[[noreturn]] void fail(sqlite3* db, int rc, std::string_view operation) {
  const char* message = db != nullptr ? sqlite3_errmsg(db) : sqlite3_errstr(rc);
  throw StoreError(std::string(operation) + ": " + message);
}

// The one place an SQLite result code becomes a StoreError ("append_batch: database or disk is
// full").
void check(sqlite3* db, int rc, std::string_view operation) {
  if (rc != SQLITE_OK) fail(db, rc, operation);
}

// One sqlite3 connection and its prepared statements, used by one thread at a time. `operation`
// names the Store method in progress, for error messages; it must point at a string that outlives
// the call (a literal).
class Connection {
 public:
  Connection(const std::string& path, int flags, std::string_view operation_name)
      : operation(operation_name) {
    sqlite3* db = nullptr;
    const int rc = sqlite3_open_v2(path.c_str(), &db,
                                   flags | SQLITE_OPEN_NOMUTEX | SQLITE_OPEN_EXRESCODE, nullptr);
    db_.reset(db);  // a handle comes back even on failure and must be closed
    check(db_.get(), rc, operation);
    check(db_.get(), sqlite3_busy_timeout(db_.get(), kBusyTimeoutMs), operation);
  }

  sqlite3* db() const { return db_.get(); }

  // `sql` is the address of a constant: it is the cache key.
  sqlite3_stmt* statement(const char* sql) {
    StatementPtr& cached = statements_[sql];
    if (!cached) {
      sqlite3_stmt* prepared = nullptr;
      check(db(), sqlite3_prepare_v3(db(), sql, -1, SQLITE_PREPARE_PERSISTENT, &prepared, nullptr),
            operation);
      cached.reset(prepared);
    }
    return cached.get();
  }

  // Pragmas and scripts: no parameters, rows ignored, not cached.
  void exec(const std::string& sql) {
    check(db(), sqlite3_exec(db(), sql.c_str(), nullptr, nullptr, nullptr), operation);
  }

  std::string_view operation;

 private:
  DatabasePtr db_;  // declared first: statements are finalized before the database closes
  std::unordered_map<const char*, StatementPtr> statements_;
};

// A cached statement in use: bind, step, read columns; on scope exit it is reset and unbound.
// Text and blobs are bound without copying (SQLITE_STATIC): the bound string must outlive the
// Statement, so never bind a temporary.
class Statement {
 public:
  Statement(Connection& connection, const char* sql)
      : connection_(connection), statement_(connection.statement(sql)) {}
  ~Statement() {
    sqlite3_reset(statement_);
    sqlite3_clear_bindings(statement_);
  }
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  Statement& bind_int(int i, std::int64_t value) {
    return checked(sqlite3_bind_int64(statement_, i, value));
  }
  Statement& bind_real(int i, double value) {
    return checked(sqlite3_bind_double(statement_, i, value));
  }
  // A null data pointer would bind NULL; an empty string_view may have one.
  Statement& bind_text(int i, std::string_view text) {
    return checked(sqlite3_bind_text64(statement_, i, text.empty() ? "" : text.data(), text.size(),
                                       SQLITE_STATIC, SQLITE_UTF8));
  }
  Statement& bind_blob(int i, std::string_view bytes) {
    return checked(sqlite3_bind_blob64(statement_, i, bytes.empty() ? "" : bytes.data(),
                                       bytes.size(), SQLITE_STATIC));
  }
  // LIMIT takes a signed 64-bit integer; larger limits mean "all".
  Statement& bind_limit(int i, std::size_t limit) {
    constexpr auto kMax = static_cast<std::size_t>(std::numeric_limits<std::int64_t>::max());
    return bind_int(i, static_cast<std::int64_t>(std::min(limit, kMax)));
  }

  // True when a row is ready, false when the statement has finished.
  bool step() {
    const int rc = sqlite3_step(statement_);
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    fail(connection_.db(), rc, connection_.operation);
  }
  void run() {
    while (step()) {
    }
  }
  std::int64_t changes() const { return sqlite3_changes64(connection_.db()); }

  bool is_null(int column) const { return sqlite3_column_type(statement_, column) == SQLITE_NULL; }
  std::int64_t integer(int column) const { return sqlite3_column_int64(statement_, column); }
  // SQLite stores NaN as NULL; reading NULL back as NaN makes every double round-trip.
  double real(int column) const {
    return is_null(column) ? std::numeric_limits<double>::quiet_NaN()
                           : sqlite3_column_double(statement_, column);
  }
  std::optional<double> optional_real(int column) const {
    if (is_null(column)) return std::nullopt;
    return sqlite3_column_double(statement_, column);
  }
  std::string text(int column) const {
    const unsigned char* data = sqlite3_column_text(statement_, column);
    const int size = sqlite3_column_bytes(statement_, column);  // after sqlite3_column_text
    if (data == nullptr) return {};
    return {reinterpret_cast<const char*>(data), static_cast<std::size_t>(size)};
  }
  // Valid until the next step() or the Statement's end.
  std::string_view blob_view(int column) const {
    const void* data = sqlite3_column_blob(statement_, column);
    const int size = sqlite3_column_bytes(statement_, column);  // after sqlite3_column_blob
    if (data == nullptr) return {};                             // also a zero-length blob
    return {static_cast<const char*>(data), static_cast<std::size_t>(size)};
  }
  std::string blob(int column) const { return std::string(blob_view(column)); }

 private:
  Statement& checked(int rc) {
    check(connection_.db(), rc, connection_.operation);
    return *this;
  }

  Connection& connection_;
  sqlite3_stmt* statement_;  // owned by the connection's cache
};

constexpr const char* kBegin = "BEGIN IMMEDIATE";
constexpr const char* kCommit = "COMMIT";

// BEGIN IMMEDIATE ... COMMIT, rolled back when destroyed uncommitted (an exception, or a call that
// decides to write nothing). IMMEDIATE takes the write lock at BEGIN: a writer in another process
// makes this one wait in busy_timeout before it has done anything, rather than failing it with
// SQLITE_BUSY_SNAPSHOT halfway, as upgrading a read transaction can.
class Transaction {
 public:
  explicit Transaction(Connection& connection) : connection_(connection) {
    Statement(connection_, kBegin).run();
  }
  ~Transaction() {
    // After some errors (disk full, I/O) SQLite has already rolled back.
    if (!committed_ && sqlite3_get_autocommit(connection_.db()) == 0) {
      sqlite3_exec(connection_.db(), "ROLLBACK", nullptr, nullptr, nullptr);
    }
  }
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;

  void commit() {
    Statement(connection_, kCommit).run();
    committed_ = true;
  }

 private:
  Connection& connection_;
  bool committed_ = false;
};

// The columns of SessionRecord, in its order.
#define PEDONAV_SESSION_COLUMNS                                                           \
  "id, owner, device_id, name, created_at_ms, settings_json, summary_json, batch_count, " \
  "sample_count, max_seq, steps_behind"

constexpr const char* kUserVersion = "PRAGMA user_version";
constexpr const char* kJournalModeWal = "PRAGMA journal_mode = WAL";
constexpr const char* kInsertSession = "INSERT INTO sessions (" PEDONAV_SESSION_COLUMNS
                                       ") VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11) "
                                       "ON CONFLICT (id) DO NOTHING";
constexpr const char* kFindSession =
    "SELECT " PEDONAV_SESSION_COLUMNS " FROM sessions WHERE id = ?1 AND owner = ?2";
constexpr const char* kListSessions = "SELECT " PEDONAV_SESSION_COLUMNS
                                      " FROM sessions WHERE owner = ?1 "
                                      "ORDER BY created_at_ms DESC, id DESC LIMIT ?2";
// Row values compare (created_at_ms, id) as the ORDER BY does; an unknown before_id makes the
// subquery NULL and the page empty.
constexpr const char* kListSessionsBefore =
    "SELECT " PEDONAV_SESSION_COLUMNS
    " FROM sessions WHERE owner = ?1 AND (created_at_ms, id) < "
    "(SELECT created_at_ms, id FROM sessions WHERE id = ?3 AND owner = ?1) "
    "ORDER BY created_at_ms DESC, id DESC LIMIT ?2";
constexpr const char* kCountSessions = "SELECT count(*) FROM sessions WHERE owner = ?1";
// Batches, steps and track points go by ON DELETE CASCADE.
constexpr const char* kDeleteSession = "DELETE FROM sessions WHERE id = ?1 AND owner = ?2";
constexpr const char* kFindSid = "SELECT sid FROM sessions WHERE id = ?1";
constexpr const char* kInsertBatch =
    "INSERT INTO batches (session, seq, sample_count, received_at_ms, payload) "
    "VALUES (?1, ?2, ?3, ?4, ?5) ON CONFLICT (session, seq) DO NOTHING";
constexpr const char* kUpdateSessionAfterBatch =
    "UPDATE sessions SET summary_json = ?2, batch_count = batch_count + 1, "
    "sample_count = sample_count + ?3, max_seq = max(max_seq, ?4), steps_behind = ?5 "
    "WHERE sid = ?1";
// A step at an existing index replaces it (a resent or re-processed one). Track chunks never
// overlap (Store::load_track), so a chunk starting where one already does is a caller's error,
// refused rather than silently replacing the other's points.
constexpr const char* kPutStep =
    "INSERT OR REPLACE INTO steps (session, step_index, t_ns, length_m, heading_rad, x_m, y_m) "
    "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)";
constexpr const char* kPutTrackChunk =
    "INSERT INTO track_chunks (session, first_t_ns, points) VALUES (?1, ?2, ?3)";
constexpr const char* kHasBatch =
    "SELECT 1 FROM batches WHERE session = (SELECT sid FROM sessions WHERE id = ?1) AND seq = ?2";
constexpr const char* kLoadBatch =
    "SELECT seq, sample_count, received_at_ms, payload FROM batches "
    "WHERE session = (SELECT sid FROM sessions WHERE id = ?1) AND seq = ?2";
constexpr const char* kBatchSeqs =
    "SELECT seq FROM batches WHERE session = (SELECT sid FROM sessions WHERE id = ?1) "
    "ORDER BY seq";
constexpr const char* kLoadBatches =
    "SELECT seq, sample_count, received_at_ms, payload FROM batches "
    "WHERE session = (SELECT sid FROM sessions WHERE id = ?1) ORDER BY seq";
constexpr const char* kLoadSteps =
    "SELECT step_index, t_ns, length_m, heading_rad, x_m, y_m FROM steps "
    "WHERE session = (SELECT sid FROM sessions WHERE id = ?1) AND step_index >= ?2 "
    "ORDER BY step_index LIMIT ?3";
// The chunk holding the first point after ?2 is the last one starting at or before it (or, when
// none does, the first one after it).
constexpr const char* kLoadTrackChunks =
    "SELECT points FROM track_chunks WHERE session = ?1 AND first_t_ns >= coalesce("
    "(SELECT max(first_t_ns) FROM track_chunks WHERE session = ?1 AND first_t_ns <= ?2), ?2) "
    "ORDER BY first_t_ns";
constexpr const char* kUpdateSessionSummary =
    "UPDATE sessions SET summary_json = ?2, steps_behind = 0 WHERE sid = ?1";
constexpr const char* kDeleteSteps = "DELETE FROM steps WHERE session = ?1";
constexpr const char* kDeleteTrack = "DELETE FROM track_chunks WHERE session = ?1";
// Version 3's one row per point, read in order to be packed into chunks (kTrackChunksVersion).
// Rows of a session that is gone (deleted with foreign keys off, as the sqlite3 shell runs) are
// left behind: a chunk needs its session.
constexpr const char* kVersion3TrackPoints =
    "SELECT session, t_ns, heading_rad, x_m, y_m, ins_x_m, ins_y_m, ins_z_m, ins_vx_mps, "
    "ins_vy_mps, ins_vz_mps, accel_magnitude_mps2 FROM track_points "
    "WHERE session IN (SELECT sid FROM sessions) ORDER BY session, t_ns";
constexpr const char* kUpdateSessionResults =
    "UPDATE sessions SET settings_json = ?2, summary_json = ?3, steps_behind = 0 WHERE sid = ?1";
// Each profile field is written by a statement of its own that names only its column: a read,
// modify and write of the whole row lost one of two fields stored at once (issue 29).
constexpr const char* kPutDeviceStepLength =
    "INSERT INTO devices (owner, device_id, step_length_m, calibration_json, updated_at_ms) "
    "VALUES (?1, ?2, ?3, '', ?4) ON CONFLICT (owner, device_id) DO UPDATE SET "
    "step_length_m = excluded.step_length_m, updated_at_ms = excluded.updated_at_ms";
constexpr const char* kPutDeviceCalibration =
    "INSERT INTO devices (owner, device_id, step_length_m, calibration_json, updated_at_ms) "
    "VALUES (?1, ?2, NULL, ?3, ?4) ON CONFLICT (owner, device_id) DO UPDATE SET "
    "calibration_json = excluded.calibration_json, updated_at_ms = excluded.updated_at_ms";
constexpr const char* kFindDevice =
    "SELECT step_length_m, calibration_json, updated_at_ms FROM devices "
    "WHERE owner = ?1 AND device_id = ?2";
constexpr const char* kCreatePushToken =
    "INSERT OR IGNORE INTO push_tokens (id, owner, app, label, token_sha256, created_at_ms) "
    "VALUES (?1, ?2, ?3, ?4, ?5, ?6)";
#define PEDONAV_PUSH_TOKEN_COLUMNS \
  "id, owner, app, label, token_sha256, created_at_ms, revoked_at_ms FROM push_tokens "
constexpr const char* kFindPushToken =
    "SELECT " PEDONAV_PUSH_TOKEN_COLUMNS "WHERE token_sha256 = ?1";
constexpr const char* kListPushTokens =
    "SELECT " PEDONAV_PUSH_TOKEN_COLUMNS "WHERE owner = ?1 ORDER BY created_at_ms, id";
#undef PEDONAV_PUSH_TOKEN_COLUMNS
constexpr const char* kRevokePushToken =
    "UPDATE push_tokens SET revoked_at_ms = ?3 "
    "WHERE owner = ?1 AND id = ?2 AND revoked_at_ms IS NULL";
constexpr const char* kPutPushRecording =
    "INSERT OR REPLACE INTO push_recordings (token_id, device_id, owner, session_id, first_t_ns) "
    "VALUES (?1, ?2, ?3, ?4, ?5)";
constexpr const char* kDeletePushRecording =
    "DELETE FROM push_recordings WHERE token_id = ?1 AND device_id = ?2 AND session_id = ?3";
constexpr const char* kListPushRecordings =
    "SELECT token_id, device_id, owner, session_id, first_t_ns FROM push_recordings "
    "ORDER BY token_id, device_id";
// Reads the schema page, so it fails when the file is unreadable.
constexpr const char* kPing = "SELECT count(*) FROM sqlite_schema";

#undef PEDONAV_SESSION_COLUMNS

SessionRecord read_session(const Statement& row) {
  SessionRecord session;
  session.id = row.text(0);
  session.owner = row.text(1);
  session.device_id = row.text(2);
  session.name = row.text(3);
  session.created_at_ms = row.integer(4);
  session.settings_json = row.text(5);
  session.summary_json = row.text(6);
  session.batch_count = row.integer(7);
  session.sample_count = row.integer(8);
  session.max_seq = row.integer(9);
  session.steps_behind = row.integer(10);
  return session;
}

// Step indices are unsigned in core and INTEGER (signed 64-bit) in SQLite; no session reaches 2^63.
std::int64_t to_sql_index(std::uint64_t index) {
  constexpr auto kMax = static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max());
  return static_cast<std::int64_t>(std::min(index, kMax));
}

void put_step(Connection& connection, std::int64_t sid, const core::Step& step) {
  Statement(connection, kPutStep)
      .bind_int(1, sid)
      .bind_int(2, to_sql_index(step.index))
      .bind_int(3, step.t_ns)
      .bind_real(4, step.length_m)
      .bind_real(5, step.heading_rad)
      .bind_real(6, step.position_m.x())
      .bind_real(7, step.position_m.y())
      .run();
}

// The points in time order, in chunks of at most kChunkPoints keyed by their first point's time.
// A batch's points are one chunk; a whole session's (re-processing, a reload) is split, so that
// a page of its track reads a few chunks, not all of them.
void put_track_points(Connection& connection, std::int64_t sid,
                      std::span<const core::TrackPoint> points) {
  constexpr std::size_t kChunkPoints = 64;
  if (points.empty()) return;
  const auto earlier = [](const core::TrackPoint& a, const core::TrackPoint& b) {
    return a.t_ns < b.t_ns;
  };
  std::vector<core::TrackPoint> sorted;
  if (!std::is_sorted(points.begin(), points.end(), earlier)) {
    sorted.assign(points.begin(), points.end());
    std::stable_sort(sorted.begin(), sorted.end(), earlier);
    points = sorted;
  }
  for (std::size_t at = 0; at < points.size(); at += kChunkPoints) {
    const std::span<const core::TrackPoint> part =
        points.subspan(at, std::min(kChunkPoints, points.size() - at));
    const std::string chunk = pack_track_points(part);
    Statement(connection, kPutTrackChunk)
        .bind_int(1, sid)
        .bind_int(2, part.front().t_ns)
        .bind_blob(3, chunk)
        .run();
  }
}

// Packs version 3's track_points rows into chunks, session by session, and drops the table.
void move_track_points_into_chunks(Connection& connection) {
  std::int64_t sid = 0;
  std::vector<core::TrackPoint> session_points;
  {
    Statement rows(connection, kVersion3TrackPoints);
    while (rows.step()) {
      if (!session_points.empty() && rows.integer(0) != sid) {
        put_track_points(connection, sid, session_points);
        session_points.clear();
      }
      sid = rows.integer(0);
      session_points.push_back({.t_ns = rows.integer(1),
                                .heading_rad = rows.real(2),
                                .position_m = {rows.real(3), rows.real(4)},
                                .ins_position_m = {rows.real(5), rows.real(6), rows.real(7)},
                                .ins_velocity_mps = {rows.real(8), rows.real(9), rows.real(10)},
                                .accel_magnitude_mps2 = rows.real(11)});
    }
  }
  put_track_points(connection, sid, session_points);
  connection.exec("DROP TABLE track_points");
}

// The session's integer key; a missing session is an error, because the API checks that it
// exists (and belongs to the caller) before writing to it.
std::int64_t require_sid(Connection& connection, std::string_view session_id) {
  Statement find(connection, kFindSid);
  find.bind_text(1, session_id);
  if (!find.step()) {
    throw StoreError(std::string(connection.operation) + ": no session '" +
                     std::string(session_id) + "'");
  }
  return find.integer(0);
}

// The rows of one append_batch call, inside the caller's transaction. False, having written
// nothing, when the session already has this seq.
bool insert_batch(Connection& connection, const BatchWrite& batch_write) {
  const std::int64_t sid = require_sid(connection, batch_write.session_id);
  const BatchRecord& batch = batch_write.batch;
  {
    Statement insert(connection, kInsertBatch);
    insert.bind_int(1, sid)
        .bind_int(2, batch.seq)
        .bind_int(3, batch.sample_count)
        .bind_int(4, batch.received_at_ms)
        .bind_blob(5, batch.payload)
        .run();
    if (insert.changes() == 0) return false;
  }
  for (const core::Step& step : batch_write.new_steps) put_step(connection, sid, step);
  put_track_points(connection, sid, batch_write.new_track_points);
  Statement(connection, kUpdateSessionAfterBatch)
      .bind_int(1, sid)
      .bind_text(2, batch_write.summary_json)
      .bind_int(3, batch.sample_count)
      .bind_int(4, batch.seq)
      .bind_int(5, batch_write.steps_behind)
      .run();
  return true;
}

// Brings the file to the latest schema in one transaction: a failed migration leaves it at its old
// version. Reading user_version inside the write transaction keeps two processes opening a fresh
// file at once from both running version 1.
void migrate(Connection& connection) {
  const std::span<const char* const> migrations = sqlite_migrations();
  const auto latest = static_cast<std::int64_t>(migrations.size());
  Transaction transaction(connection);
  std::int64_t version = 0;
  {
    Statement query(connection, kUserVersion);
    if (query.step()) version = query.integer(0);
  }
  if (version > latest) {
    throw StoreError(std::string(connection.operation) + ": schema version " +
                     std::to_string(version) + " is newer than this build's " +
                     std::to_string(latest));
  }
  if (version == latest) return;
  for (std::int64_t v = version; v < latest; ++v) {
    connection.exec(migrations[static_cast<std::size_t>(v)]);
    if (static_cast<std::size_t>(v + 1) == kTrackChunksVersion) {
      move_track_points_into_chunks(connection);
    }
  }
  connection.exec("PRAGMA user_version = " + std::to_string(latest));
  transaction.commit();
}

// Checkpoints on a thread of its own. A checkpoint copies the pages appended to the WAL into the
// database file and, at synchronous=NORMAL, fsyncs both files. Done by the committing thread, as
// SQLite's autocheckpoint does, it stalls about every hundredth append for milliseconds. Installing
// this WAL hook replaces the autocheckpoint, and a passive checkpoint runs beside the writes
// instead, never blocking them.
//
// A checkpoint that runs while commits go on never quite catches up, and SQLite restarts the WAL
// from its beginning only when one has: left alone the WAL would grow as long as the load lasts.
// So when a pass leaves at least kRestartFrames, the writer runs a short pass itself after its
// next commit, copying only what was appended meanwhile, and its next write starts the WAL over.
// Every write waits for that pass, so the thread first passes again until little is left to copy,
// and syncs the database file after each of its passes, which SQLite does only in a complete one.
// At kMaxWalFrames (the thread fell behind) the writer checkpoints whatever the thread is doing.
class Checkpointer {
 public:
  explicit Checkpointer(const std::string& path)
      : connection_(open_connection(path)), thread_([this] { run(); }) {}
  ~Checkpointer() { stop(); }

  // Ends the thread; then whether the database file failed (failed()), final from here on.
  bool stop() {
    {
      const std::lock_guard lock(mutex_);
      stopping_ = true;
    }
    wanted_.notify_one();
    if (thread_.joinable()) thread_.join();
    if (failed()) sqlite3_db_config(connection_.db(), SQLITE_DBCONFIG_NO_CKPT_ON_CLOSE, 1, nullptr);
    return failed();
  }
  Checkpointer(const Checkpointer&) = delete;
  Checkpointer& operator=(const Checkpointer&) = delete;

  // Installed as the writer connection's WAL hook: called on the writing thread after each commit,
  // with the WAL's length in frames.
  static int on_commit(void* self, sqlite3* writer, const char*, int wal_frames) {
    auto& checkpointer = *static_cast<Checkpointer*>(self);
    if (checkpointer.failed()) return SQLITE_OK;  // see failed()
    if (!checkpointer.committed(wal_frames)) return SQLITE_OK;
    const int rc =
        sqlite3_wal_checkpoint_v2(writer, nullptr, SQLITE_CHECKPOINT_PASSIVE, nullptr, nullptr);
    if (rc == SQLITE_OK) {
      checkpointer.restart_wanted_ = false;
    } else if (is_write_back_error(rc)) {
      checkpointer.stop_on_failure("the writer's checkpoint", rc);
    }
    return SQLITE_OK;
  }

  // A pass could not write or sync the database file. Its frames may count as copied while their
  // pages never reached the disk, so no pass may complete the WAL and restart it over them: the
  // store stops writing and is unready, and closes without a checkpoint; the next process recovers
  // the WAL from its start (a fresh wal-index has copied nothing) and copies every frame again.
  bool failed() const { return failed_.load(); }

 private:
  // True when the writer should checkpoint now.
  bool committed(int wal_frames) {
    {
      const std::lock_guard lock(mutex_);
      // A shorter WAL than last time has restarted: all of it is new.
      pending_frames_ +=
          wal_frames >= last_wal_frames_ ? wal_frames - last_wal_frames_ : wal_frames;
      last_wal_frames_ = wal_frames;
      if (pending_frames_ >= kCheckpointFrames) wanted_.notify_one();
    }
    return restart_wanted_ || wal_frames >= kMaxWalFrames;
  }

  void run() {
    std::unique_lock lock(mutex_);
    while (true) {
      // No pass while the writer's is due: it would make the writer's fail (SQLITE_BUSY).
      wanted_.wait(lock, [this] {
        return stopping_ || (pending_frames_ >= kCheckpointFrames && !restart_wanted_);
      });
      if (stopping_) return;
      pending_frames_ = 0;
      lock.unlock();
      Pass pass = checkpoint();
      if (pass.wal_frames >= kRestartFrames) {
        // The writer's pass stalls every write while it copies what the WAL gained since this
        // pass began. Passes in a row shrink that to what one short pass lets in.
        for (int extra = 0; extra < kMaxCatchUpPasses && catch_up(pass); ++extra) {
          pass = checkpoint();
        }
        restart_wanted_ = true;
      }
      if (failed()) return;
      lock.lock();
    }
  }

  // A connection learns that the database is in WAL mode when it first reads it; until then a
  // checkpoint does nothing.
  static Connection open_connection(const std::string& path) {
    Connection connection(path, SQLITE_OPEN_READWRITE, "open checkpointer");
    Statement(connection, kPing).step();
    return connection;
  }

  // One passive checkpoint, then a sync of the database file: the WAL's length in frames and how
  // many of them are in the database file now, both 0 when it failed. A failed checkpoint (another
  // process holding the checkpoint lock, an I/O error) is left for the next pass; writes go on into
  // the WAL meanwhile.
  struct Pass {
    int wal_frames = 0;
    int copied_frames = 0;
  };
  Pass checkpoint() {
    Pass pass;
    const int rc = sqlite3_wal_checkpoint_v2(connection_.db(), nullptr, SQLITE_CHECKPOINT_PASSIVE,
                                             &pass.wal_frames, &pass.copied_frames);
    if (is_write_back_error(rc)) {
      stop_on_failure("a checkpoint", rc);
      return {};
    }
    if (rc != SQLITE_OK || pass.wal_frames < 0) return {};  // -1: not in WAL mode
    sync_database_file();
    return failed() ? Pass{} : pass;
  }

  // A checkpoint's failure to write the database file (an I/O error, a full disk), not the lock
  // another connection holds.
  static bool is_write_back_error(int rc) {
    return rc != SQLITE_OK && (rc & 0xff) != SQLITE_BUSY && (rc & 0xff) != SQLITE_LOCKED;
  }

  // From this thread or the writer's (its own pass): stop() makes the close skip its checkpoint.
  void stop_on_failure(const char* what, int rc) {
    std::fprintf(stderr,
                 "checkpointer: %s of the database file failed (%s); the store stops writing "
                 "and is unready until the server restarts\n",
                 what, sqlite3_errstr(rc));
    failed_ = true;
  }

  // Whether `pass` succeeded and left more than kHandoverFrames of the WAL at the writer's last
  // commit to copy.
  bool catch_up(const Pass& pass) {
    if (pass.wal_frames <= 0) return false;
    const std::lock_guard lock(mutex_);
    return !stopping_ && last_wal_frames_ - pass.copied_frames > kHandoverFrames;
  }

  // SQLite syncs the database file only in a pass that copies the whole WAL, the writer's: left to
  // it, that sync flushes every page this thread copied since the WAL last restarted (~30 ms for
  // 8,000 frames here) while every write waits. Synced here after each pass, it is left the few
  // pages the writer's own pass copies. Linux reports a write-back error once per open file: once
  // this sync has taken it, nothing else would learn of it, hence failed().
  void sync_database_file() {
    sqlite3_file* file = nullptr;
    if (sqlite3_file_control(connection_.db(), "main", SQLITE_FCNTL_FILE_POINTER, &file) !=
            SQLITE_OK ||
        file == nullptr || file->pMethods == nullptr) {
      return;
    }
    const int rc = file->pMethods->xSync(file, SQLITE_SYNC_NORMAL);
    if (rc != SQLITE_OK) stop_on_failure("a sync", rc);
  }

  Connection connection_;
  std::mutex mutex_;
  std::condition_variable wanted_;
  int pending_frames_ = 0;  // appended since the last pass began
  int last_wal_frames_ = 0;
  bool stopping_ = false;
  std::atomic<bool> failed_{false};          // set by the thread only
  std::atomic<bool> restart_wanted_{false};  // set by the thread, cleared by the writer
  std::thread thread_;                       // last: starts once everything above is initialised
};

PushTokenRecord push_token_row(const Statement& query) {
  return PushTokenRecord{.id = query.text(0),
                         .owner = query.text(1),
                         .app = query.text(2),
                         .label = query.text(3),
                         .token_sha256 = query.text(4),
                         .created_at_ms = query.integer(5),
                         .revoked_at_ms = query.is_null(6)
                                              ? std::nullopt
                                              : std::optional<std::int64_t>(query.integer(6))};
}

class SqliteStore final : public Store {
 public:
  explicit SqliteStore(const std::string& path)
      : path_(path),
        open_operation_("open " + path),
        in_memory_(path.empty() || path == ":memory:"),
        writer_(path, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, open_operation_) {
    std::string mode;
    {
      Statement query(writer_, kJournalModeWal);
      if (query.step()) mode = query.text(0);
    }
    if (mode != "wal" && !in_memory_) {
      throw StoreError(open_operation_ + ": the file cannot use a WAL journal (journal_mode is '" +
                       mode + "')");
    }
    writer_.exec("PRAGMA synchronous = NORMAL");
    writer_.exec("PRAGMA foreign_keys = ON");
    writer_.exec(kJournalSizeLimit);
    migrate(writer_);
    if (!in_memory_) {
      checkpointer_ = std::make_unique<Checkpointer>(path_);
      sqlite3_wal_hook(writer_.db(), &Checkpointer::on_commit, checkpointer_.get());
    }
  }

  ~SqliteStore() override {
    // No commit may reach the hook once the checkpointer is gone; closing the writer last then
    // checkpoints what is left and removes the WAL, unless the database file failed.
    sqlite3_wal_hook(writer_.db(), nullptr, nullptr);
    // Stopped first, so that a pass failing now is seen before the writer closes.
    if (checkpointer_ && checkpointer_->stop()) {
      sqlite3_db_config(writer_.db(), SQLITE_DBCONFIG_NO_CKPT_ON_CLOSE, 1, nullptr);
      for (const std::unique_ptr<Connection>& reader : idle_readers_) {
        sqlite3_db_config(reader->db(), SQLITE_DBCONFIG_NO_CKPT_ON_CLOSE, 1, nullptr);
      }
    }
  }
  SqliteStore(const SqliteStore&) = delete;
  SqliteStore& operator=(const SqliteStore&) = delete;

  bool create_session(const SessionRecord& session) override {
    return write("create_session", [&](Connection& connection) {
      Transaction transaction(connection);
      Statement insert(connection, kInsertSession);
      insert.bind_text(1, session.id)
          .bind_text(2, session.owner)
          .bind_text(3, session.device_id)
          .bind_text(4, session.name)
          .bind_int(5, session.created_at_ms)
          .bind_text(6, session.settings_json)
          .bind_text(7, session.summary_json)
          .bind_int(8, session.batch_count)
          .bind_int(9, session.sample_count)
          .bind_int(10, session.max_seq)
          .bind_int(11, session.steps_behind)
          .run();
      if (insert.changes() == 0) return false;
      transaction.commit();
      return true;
    });
  }

  std::optional<SessionRecord> find_session(std::string_view owner, std::string_view id) override {
    return read("find_session", [&](Connection& connection) -> std::optional<SessionRecord> {
      Statement query(connection, kFindSession);
      query.bind_text(1, id).bind_text(2, owner);
      if (!query.step()) return std::nullopt;
      return read_session(query);
    });
  }

  std::vector<SessionRecord> list_sessions(std::string_view owner, std::size_t limit,
                                           std::optional<std::string> before_id) override {
    return read("list_sessions", [&](Connection& connection) {
      Statement query(connection, before_id ? kListSessionsBefore : kListSessions);
      query.bind_text(1, owner).bind_limit(2, limit);
      if (before_id) query.bind_text(3, *before_id);
      std::vector<SessionRecord> sessions;
      while (query.step()) sessions.push_back(read_session(query));
      return sessions;
    });
  }

  std::int64_t count_sessions(std::string_view owner) override {
    return read("count_sessions", [&](Connection& connection) {
      Statement query(connection, kCountSessions);
      query.bind_text(1, owner);
      return query.step() ? query.integer(0) : 0;
    });
  }

  bool delete_session(std::string_view owner, std::string_view id) override {
    return write("delete_session", [&](Connection& connection) {
      Transaction transaction(connection);
      Statement remove(connection, kDeleteSession);
      remove.bind_text(1, id).bind_text(2, owner).run();
      if (remove.changes() == 0) return false;
      transaction.commit();
      return true;
    });
  }

  // Group commit (see the top of the file): the first caller to find no group being written
  // writes the queue, its own call included; the others wait for it.
  bool append_batch(const BatchWrite& batch_write) override {
    PendingAppend pending;
    pending.write = &batch_write;
    std::unique_lock lock(appends_mutex_);
    queued_appends_.push_back(&pending);
    while (!pending.done) {
      if (appends_leader_) {
        pending.wake.wait(lock);
        continue;
      }
      appends_leader_ = true;
      std::array<PendingAppend*, kMaxGroupedAppends> group_storage;
      const std::size_t size = std::min(queued_appends_.size(), kMaxGroupedAppends);
      std::copy_n(queued_appends_.begin(), size, group_storage.begin());
      queued_appends_.erase(queued_appends_.begin(),
                            queued_appends_.begin() + static_cast<std::ptrdiff_t>(size));
      const std::span<PendingAppend* const> group(group_storage.data(), size);
      lock.unlock();
      write_appends(group);
      lock.lock();
      // Each caller of the group is woken alone, and the first still queued leads the next group:
      // a broadcast would wake every waiting thread (hundreds under load) to find nothing to do.
      for (PendingAppend* written : group) {
        written->done = true;
        if (written != &pending) written->wake.notify_one();
      }
      appends_leader_ = false;
      if (!queued_appends_.empty()) queued_appends_.front()->wake.notify_one();
    }
    if (pending.error) std::rethrow_exception(pending.error);
    return pending.accepted;
  }

  bool append_batches(std::span<const BatchWrite> writes) override {
    return write("append_batches", [&](Connection& connection) {
      Transaction transaction(connection);
      for (const BatchWrite& batch_write : writes) {
        if (!insert_batch(connection, batch_write)) return false;  // rolled back
      }
      transaction.commit();
      return true;
    });
  }

  bool has_batch(std::string_view session_id, std::int64_t seq) override {
    return read("has_batch", [&](Connection& connection) {
      Statement query(connection, kHasBatch);
      query.bind_text(1, session_id).bind_int(2, seq);
      return query.step();
    });
  }

  std::vector<std::int64_t> batch_seqs(std::string_view session_id) override {
    return read("batch_seqs", [&](Connection& connection) {
      Statement query(connection, kBatchSeqs);
      query.bind_text(1, session_id);
      std::vector<std::int64_t> seqs;
      while (query.step()) seqs.push_back(query.integer(0));
      return seqs;
    });
  }

  std::optional<BatchRecord> load_batch(std::string_view session_id, std::int64_t seq) override {
    return read("load_batch", [&](Connection& connection) -> std::optional<BatchRecord> {
      Statement query(connection, kLoadBatch);
      query.bind_text(1, session_id).bind_int(2, seq);
      if (!query.step()) return std::nullopt;
      return BatchRecord{.seq = query.integer(0),
                         .sample_count = query.integer(1),
                         .received_at_ms = query.integer(2),
                         .payload = query.blob(3)};
    });
  }

  std::vector<BatchRecord> load_batches(std::string_view session_id) override {
    return read("load_batches", [&](Connection& connection) {
      Statement query(connection, kLoadBatches);
      query.bind_text(1, session_id);
      std::vector<BatchRecord> batches;
      while (query.step()) {
        batches.push_back({.seq = query.integer(0),
                           .sample_count = query.integer(1),
                           .received_at_ms = query.integer(2),
                           .payload = query.blob(3)});
      }
      return batches;
    });
  }

  std::vector<core::Step> load_steps(std::string_view session_id, std::uint64_t since_index,
                                     std::size_t limit) override {
    return read("load_steps", [&](Connection& connection) {
      Statement query(connection, kLoadSteps);
      query.bind_text(1, session_id).bind_int(2, to_sql_index(since_index)).bind_limit(3, limit);
      std::vector<core::Step> steps;
      while (query.step()) {
        core::Step step;
        step.index = static_cast<std::uint64_t>(query.integer(0));
        step.t_ns = query.integer(1);
        step.length_m = query.real(2);
        step.heading_rad = query.real(3);
        step.position_m = {query.real(4), query.real(5)};
        steps.push_back(step);
      }
      return steps;
    });
  }

  std::vector<core::TrackPoint> load_track(std::string_view session_id, std::int64_t since_t_ns,
                                           std::size_t limit) override {
    return read("load_track", [&](Connection& connection) {
      std::vector<core::TrackPoint> track;
      Statement find(connection, kFindSid);
      find.bind_text(1, session_id);
      if (!find.step()) return track;
      Statement chunks(connection, kLoadTrackChunks);
      chunks.bind_int(1, find.integer(0)).bind_int(2, since_t_ns);
      while (track.size() < limit && chunks.step()) {
        // After the last point taken: points come out strictly ascending, as by a key.
        const std::int64_t after_t_ns = track.empty() ? since_t_ns : track.back().t_ns;
        if (!unpack_track_points(chunks.blob_view(0), after_t_ns, limit, track)) {
          throw StoreError(std::string(connection.operation) + ": session '" +
                           std::string(session_id) +
                           "' has a track chunk that is not whole points");
        }
      }
      return track;
    });
  }

  void append_results(std::string_view session_id, const std::vector<core::Step>& steps,
                      const std::vector<core::TrackPoint>& track,
                      const std::string& summary_json) override {
    write("append_results", [&](Connection& connection) {
      Transaction transaction(connection);
      const std::int64_t sid = require_sid(connection, session_id);
      for (const core::Step& step : steps) put_step(connection, sid, step);
      put_track_points(connection, sid, track);
      Statement(connection, kUpdateSessionSummary)
          .bind_int(1, sid)
          .bind_text(2, summary_json)
          .run();
      transaction.commit();
    });
  }

  void replace_results(std::string_view session_id, const std::string& settings_json,
                       const std::vector<core::Step>& steps,
                       const std::vector<core::TrackPoint>& track,
                       const std::string& summary_json) override {
    write("replace_results", [&](Connection& connection) {
      Transaction transaction(connection);
      const std::int64_t sid = require_sid(connection, session_id);
      Statement(connection, kDeleteSteps).bind_int(1, sid).run();
      Statement(connection, kDeleteTrack).bind_int(1, sid).run();
      for (const core::Step& step : steps) put_step(connection, sid, step);
      put_track_points(connection, sid, track);
      Statement(connection, kUpdateSessionResults)
          .bind_int(1, sid)
          .bind_text(2, settings_json)
          .bind_text(3, summary_json)
          .run();
      transaction.commit();
    });
  }

  void put_device_step_length(std::string_view owner, std::string_view device_id,
                              double step_length_m, std::int64_t updated_at_ms) override {
    write("put_device_step_length", [&](Connection& connection) {
      Transaction transaction(connection);
      Statement(connection, kPutDeviceStepLength)
          .bind_text(1, owner)
          .bind_text(2, device_id)
          .bind_real(3, step_length_m)
          .bind_int(4, updated_at_ms)
          .run();
      transaction.commit();
    });
  }

  void put_device_calibration(std::string_view owner, std::string_view device_id,
                              const std::string& calibration_json,
                              std::int64_t updated_at_ms) override {
    write("put_device_calibration", [&](Connection& connection) {
      Transaction transaction(connection);
      Statement(connection, kPutDeviceCalibration)
          .bind_text(1, owner)
          .bind_text(2, device_id)
          .bind_text(3, calibration_json)
          .bind_int(4, updated_at_ms)
          .run();
      transaction.commit();
    });
  }

  std::optional<DeviceRecord> find_device(std::string_view owner,
                                          std::string_view device_id) override {
    return read("find_device", [&](Connection& connection) -> std::optional<DeviceRecord> {
      Statement query(connection, kFindDevice);
      query.bind_text(1, owner).bind_text(2, device_id);
      if (!query.step()) return std::nullopt;
      return DeviceRecord{.owner = std::string(owner),
                          .device_id = std::string(device_id),
                          .step_length_m = query.optional_real(0),
                          .calibration_json = query.text(1),
                          .updated_at_ms = query.integer(2)};
    });
  }

  bool create_push_token(const PushTokenRecord& token) override {
    return write("create_push_token", [&](Connection& connection) {
      Transaction transaction(connection);
      Statement insert(connection, kCreatePushToken);
      insert.bind_text(1, token.id)
          .bind_text(2, token.owner)
          .bind_text(3, token.app)
          .bind_text(4, token.label)
          .bind_text(5, token.token_sha256)
          .bind_int(6, token.created_at_ms)
          .run();
      if (insert.changes() == 0) return false;
      transaction.commit();
      return true;
    });
  }

  std::optional<PushTokenRecord> find_push_token(std::string_view token_sha256) override {
    return read("find_push_token", [&](Connection& connection) -> std::optional<PushTokenRecord> {
      Statement query(connection, kFindPushToken);
      query.bind_text(1, token_sha256);
      if (!query.step()) return std::nullopt;
      return push_token_row(query);
    });
  }

  std::vector<PushTokenRecord> list_push_tokens(std::string_view owner) override {
    return read("list_push_tokens", [&](Connection& connection) {
      Statement query(connection, kListPushTokens);
      query.bind_text(1, owner);
      std::vector<PushTokenRecord> tokens;
      while (query.step()) tokens.push_back(push_token_row(query));
      return tokens;
    });
  }

  bool revoke_push_token(std::string_view owner, std::string_view id,
                         std::int64_t now_ms) override {
    return write("revoke_push_token", [&](Connection& connection) {
      Transaction transaction(connection);
      Statement update(connection, kRevokePushToken);
      update.bind_text(1, owner).bind_text(2, id).bind_int(3, now_ms).run();
      if (update.changes() == 0) return false;
      transaction.commit();
      return true;
    });
  }

  void put_push_recording(const PushRecordingRecord& recording) override {
    write("put_push_recording", [&](Connection& connection) {
      Transaction transaction(connection);
      Statement put(connection, kPutPushRecording);
      put.bind_text(1, recording.token_id)
          .bind_text(2, recording.device_id)
          .bind_text(3, recording.owner)
          .bind_text(4, recording.session_id);
      if (recording.first_t_ns) put.bind_int(5, *recording.first_t_ns);
      put.run();
      transaction.commit();
    });
  }

  void delete_push_recording(std::string_view token_id, std::string_view device_id,
                             std::string_view session_id) override {
    write("delete_push_recording", [&](Connection& connection) {
      Transaction transaction(connection);
      Statement(connection, kDeletePushRecording)
          .bind_text(1, token_id)
          .bind_text(2, device_id)
          .bind_text(3, session_id)
          .run();
      transaction.commit();
    });
  }

  std::vector<PushRecordingRecord> list_push_recordings() override {
    return read("list_push_recordings", [&](Connection& connection) {
      Statement query(connection, kListPushRecordings);
      std::vector<PushRecordingRecord> recordings;
      while (query.step()) {
        recordings.push_back({.token_id = query.text(0),
                              .device_id = query.text(1),
                              .owner = query.text(2),
                              .session_id = query.text(3),
                              .first_t_ns = query.is_null(4)
                                                ? std::nullopt
                                                : std::optional<std::int64_t>(query.integer(4))});
      }
      return recordings;
    });
  }

  bool ping() override {
    if (disk_failed()) return false;
    try {
      return read("ping",
                  [&](Connection& connection) { return Statement(connection, kPing).step(); });
    } catch (const StoreError&) {
      return false;
    }
  }

 private:
  // One append_batch call waiting in the group-commit queue; the leader fills in the outcome.
  struct PendingAppend {
    const BatchWrite* write = nullptr;
    bool accepted = false;
    std::exception_ptr error;
    bool done = false;             // guarded by appends_mutex_
    std::condition_variable wake;  // done, or the caller is to lead the next group
  };

  // Writes a group of appends in one transaction; the caller of each learns its outcome only after
  // the commit, so an acknowledged batch is a committed one. When anything in the group fails, the
  // whole transaction is rolled back and each call is retried alone, so one bad batch fails only
  // its own call and every call stays all-or-nothing. Never throws.
  void write_appends(std::span<PendingAppend* const> group) {
    const std::lock_guard lock(writer_mutex_);
    writer_.operation = "append_batch";
    if (disk_failed()) {
      for (PendingAppend* pending : group) {
        try {
          refuse_if_disk_failed(writer_.operation);
        } catch (...) {
          pending->error = std::current_exception();
        }
      }
      return;
    }
    if (group.size() > 1) {
      try {
        Transaction transaction(writer_);
        for (PendingAppend* pending : group) {
          pending->accepted = insert_batch(writer_, *pending->write);
        }
        transaction.commit();
        return;
      } catch (...) {  // retried one by one below
      }
    }
    for (PendingAppend* pending : group) {
      try {
        Transaction transaction(writer_);
        pending->accepted = insert_batch(writer_, *pending->write);
        transaction.commit();
      } catch (...) {
        pending->accepted = false;
        pending->error = std::current_exception();
      }
    }
  }

  // Puts a read connection back into the pool when the read is over, also on an exception.
  class ReaderLease {
   public:
    ReaderLease(SqliteStore& store, std::unique_ptr<Connection> connection)
        : store_(store), connection_(std::move(connection)) {}
    ~ReaderLease() {
      {
        const std::lock_guard lock(store_.readers_mutex_);
        store_.idle_readers_.push_back(std::move(connection_));
      }
      store_.reader_idle_.notify_one();
    }
    ReaderLease(const ReaderLease&) = delete;
    ReaderLease& operator=(const ReaderLease&) = delete;
    Connection& connection() { return *connection_; }

   private:
    SqliteStore& store_;
    std::unique_ptr<Connection> connection_;
  };

  template <typename Fn>
  std::invoke_result_t<Fn&, Connection&> write(std::string_view operation, Fn&& fn) {
    const std::lock_guard lock(writer_mutex_);
    writer_.operation = operation;
    refuse_if_disk_failed(operation);
    return fn(writer_);
  }

  // Checkpointer::failed(): every committed batch is in the WAL, and stays there for the next
  // process, but no more are taken.
  bool disk_failed() const { return checkpointer_ && checkpointer_->failed(); }
  void refuse_if_disk_failed(std::string_view operation) const {
    if (disk_failed()) {
      throw StoreError(std::string(operation) +
                       ": the database file could not be written back (a checkpoint failed); "
                       "nothing more is stored until the server restarts");
    }
  }

  template <typename Fn>
  std::invoke_result_t<Fn&, Connection&> read(std::string_view operation, Fn&& fn) {
    if (in_memory_) return write(operation, std::forward<Fn>(fn));
    ReaderLease lease(*this, take_reader(operation));
    lease.connection().operation = operation;
    return fn(lease.connection());
  }

  // An idle read connection, or a new one while fewer than kMaxReaders are open; else waits for
  // one to be put back. Unbounded, a burst of phones joining at once (every session's first batch
  // reads its row) opened a connection per worker thread, each reading the schema into a cold
  // cache of its own: ~90 KB and a schema parse apiece, for reads of microseconds on two cores.
  std::unique_ptr<Connection> take_reader(std::string_view operation) {
    {
      std::unique_lock lock(readers_mutex_);
      reader_idle_.wait(lock,
                        [this] { return !idle_readers_.empty() || open_readers_ < kMaxReaders; });
      if (!idle_readers_.empty()) {
        std::unique_ptr<Connection> connection = std::move(idle_readers_.back());
        idle_readers_.pop_back();
        return connection;
      }
      ++open_readers_;
    }
    try {
      auto connection = std::make_unique<Connection>(path_, SQLITE_OPEN_READWRITE, operation);
      connection->exec("PRAGMA query_only = ON");
      return connection;
    } catch (...) {
      {
        const std::lock_guard lock(readers_mutex_);
        --open_readers_;
      }
      reader_idle_.notify_one();
      throw;
    }
  }

  const std::string path_;
  const std::string open_operation_;  // "open PATH", for errors while opening
  const bool in_memory_;
  std::mutex writer_mutex_;
  Connection writer_;
  static constexpr std::size_t kMaxReaders = 16;
  std::mutex readers_mutex_;
  std::condition_variable reader_idle_;
  std::vector<std::unique_ptr<Connection>> idle_readers_;
  std::size_t open_readers_ = 0;  // idle or leased
  std::mutex appends_mutex_;
  std::deque<PendingAppend*> queued_appends_;
  bool appends_leader_ = false;                 // a thread is writing a group
  std::unique_ptr<Checkpointer> checkpointer_;  // after writer_: stops before it closes
};

}  // namespace

std::unique_ptr<Store> open_sqlite_store(const std::string& path) {
  return std::make_unique<SqliteStore>(path);
}

}  // namespace pedonav::storage
