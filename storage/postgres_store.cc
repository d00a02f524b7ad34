// The PostgreSQL Store: the same tables and the same semantics as the SQLite one
// (storage/sqlite_store.cc describes the workload), for replicas that share one database.
//
// Connections. A pool of at most kMaxConnections libpq connections serves reads and writes alike,
// one call per connection at a time. Unlike SQLite, PostgreSQL runs writers side by side (row
// locks, READ COMMITTED), and commits that wait for the WAL flush at the same moment share one
// flush: concurrent calls are the group commit. Every commit is durable (synchronous_commit as
// the server sets it, on by default): an acknowledged batch survives the server's crash.
//
// Failures. Every failure is a StoreError (the API answers 503). A connection the server ended
// (a restart, a failover, pg_terminate_backend) is found so before its next use, when it is taken
// from the pool, and replaced: the store reconnects by itself. A read whose connection is lost
// while it runs is retried once; a write is not, since it may have committed.
//
// One round trip per batch. A batch's rows (the batch, its steps, its track chunk, the session's
// counters) are written by one statement of data-modifying CTEs, its steps and chunks passed as
// arrays: a statement outside a transaction block is its own transaction, so the batch is stored
// whole or not at all with no BEGIN and COMMIT. Measured with 500-sample batches on one thread
// (fsync off, to time the statements): 1,200 appends/s with a statement per row in a
// transaction, 2,900 with one. About half of the server's time then goes to writing the payload
// out of line (TOAST, in ~2 KB chunks) and extending the TOAST table. Grouping appends into one
// transaction, as the SQLite store does, did not pay here: concurrent commits already share the
// WAL flushes, and one connection per group serialised the statements.
//
// Statements are prepared per connection at their first use, every parameter and result in
// binary: a payload travels as raw bytea and a double bit for bit.
#include <algorithm>
#include <condition_variable>
#include <cstdint>
#include <limits>
#include <memory>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

#include "storage/open_store.h"
#include "storage/pg_connection.h"
#include "storage/postgres_schema.h"
#include "storage/store.h"
#include "storage/track_chunk.h"

namespace pedonav::storage {
namespace {

using pg::Connection;
using pg::Params;
using pg::Result;

// Connections open at most: enough for the HTTP workers' concurrent calls on two cores, few
// enough for a server's max_connections (100 by default) to hold several replicas.
constexpr std::size_t kMaxConnections = 16;
// Serialises two replicas migrating one database at once (an arbitrary key: "pedonav").
constexpr const char* kMigrationLock = "SELECT pg_advisory_xact_lock(7370656)";

#define PEDONAV_SESSION_COLUMNS                                                           \
  "id, owner, device_id, name, created_at_ms, settings_json, summary_json, batch_count, " \
  "sample_count, max_seq, steps_behind"

constexpr const char* kInsertSession = "INSERT INTO sessions (" PEDONAV_SESSION_COLUMNS
                                       ") VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11) "
                                       "ON CONFLICT (id) DO NOTHING";
constexpr const char* kFindSession =
    "SELECT " PEDONAV_SESSION_COLUMNS " FROM sessions WHERE id = $1 AND owner = $2";
constexpr const char* kListSessions = "SELECT " PEDONAV_SESSION_COLUMNS
                                      " FROM sessions WHERE owner = $1 "
                                      "ORDER BY created_at_ms DESC, id DESC LIMIT $2";
// An unknown before_id makes the subquery NULL and the page empty.
constexpr const char* kListSessionsBefore =
    "SELECT " PEDONAV_SESSION_COLUMNS
    " FROM sessions WHERE owner = $1 AND (created_at_ms, id) < "
    "(SELECT created_at_ms, id FROM sessions WHERE id = $3 AND owner = $1) "
    "ORDER BY created_at_ms DESC, id DESC LIMIT $2";
#undef PEDONAV_SESSION_COLUMNS
constexpr const char* kCountSessions = "SELECT count(*) FROM sessions WHERE owner = $1";
constexpr const char* kDeleteSession = "DELETE FROM sessions WHERE id = $1 AND owner = $2";
constexpr const char* kFindSid = "SELECT sid FROM sessions WHERE id = $1";
// A batch in one statement: nothing is written when the session has the seq (b is empty) or does
// not exist (s is empty), which the two counts tell apart. Steps at an index the session has
// replace theirs (a resent or re-processed step), as put_step does.
constexpr const char* kAppendBatch =
    "WITH s AS (SELECT sid FROM sessions WHERE id = $1), "
    "b AS (INSERT INTO batches (session, seq, sample_count, received_at_ms, payload) "
    "SELECT sid, $2, $3, $4, $5 FROM s ON CONFLICT (session, seq) DO NOTHING RETURNING session), "
    "st AS (INSERT INTO steps (session, step_index, t_ns, length_m, heading_rad, x_m, y_m) "
    "SELECT b.session, u.* FROM b, unnest($6::bigint[], $7::bigint[], $8::float8[], "
    "$9::float8[], $10::float8[], $11::float8[]) AS u "
    "ON CONFLICT (session, step_index) DO UPDATE SET t_ns = excluded.t_ns, "
    "length_m = excluded.length_m, heading_rad = excluded.heading_rad, x_m = excluded.x_m, "
    "y_m = excluded.y_m), "
    "tc AS (INSERT INTO track_chunks (session, first_t_ns, points) "
    "SELECT b.session, c.* FROM b, unnest($12::bigint[], $13::bytea[]) AS c), "
    "u AS (UPDATE sessions SET summary_json = $14, batch_count = batch_count + 1, "
    "sample_count = sample_count + $3, max_seq = greatest(max_seq, $2), steps_behind = $15 "
    "WHERE sid = (SELECT session FROM b)) "
    "SELECT (SELECT count(*) FROM s), (SELECT count(*) FROM b)";
constexpr const char* kPutStep =
    "INSERT INTO steps (session, step_index, t_ns, length_m, heading_rad, x_m, y_m) "
    "VALUES ($1, $2, $3, $4, $5, $6, $7) ON CONFLICT (session, step_index) DO UPDATE SET "
    "t_ns = excluded.t_ns, length_m = excluded.length_m, heading_rad = excluded.heading_rad, "
    "x_m = excluded.x_m, y_m = excluded.y_m";
constexpr const char* kPutTrackChunk =
    "INSERT INTO track_chunks (session, first_t_ns, points) VALUES ($1, $2, $3)";
constexpr const char* kHasBatch =
    "SELECT 1 FROM batches WHERE session = (SELECT sid FROM sessions WHERE id = $1) AND seq = $2";
constexpr const char* kLoadBatch =
    "SELECT seq, sample_count, received_at_ms, payload FROM batches "
    "WHERE session = (SELECT sid FROM sessions WHERE id = $1) AND seq = $2";
constexpr const char* kBatchSeqs =
    "SELECT seq FROM batches WHERE session = (SELECT sid FROM sessions WHERE id = $1) "
    "ORDER BY seq";
constexpr const char* kLoadBatches =
    "SELECT seq, sample_count, received_at_ms, payload FROM batches "
    "WHERE session = (SELECT sid FROM sessions WHERE id = $1) ORDER BY seq";
constexpr const char* kLoadSteps =
    "SELECT step_index, t_ns, length_m, heading_rad, x_m, y_m FROM steps "
    "WHERE session = (SELECT sid FROM sessions WHERE id = $1) AND step_index >= $2 "
    "ORDER BY step_index LIMIT $3";
// The chunk holding the first point after $2 is the last one starting at or before it (or, when
// none does, the first one after it); every later chunk holds at least one point after $2, so
// $3 = limit + 1 chunks hold the page.
constexpr const char* kLoadTrackChunks =
    "SELECT points FROM track_chunks WHERE session = $1 AND first_t_ns >= coalesce("
    "(SELECT max(first_t_ns) FROM track_chunks WHERE session = $1 AND first_t_ns <= $2), $2) "
    "ORDER BY first_t_ns LIMIT $3";
constexpr const char* kUpdateSessionSummary =
    "UPDATE sessions SET summary_json = $2, steps_behind = 0 WHERE sid = $1";
constexpr const char* kDeleteSteps = "DELETE FROM steps WHERE session = $1";
constexpr const char* kDeleteTrack = "DELETE FROM track_chunks WHERE session = $1";
constexpr const char* kUpdateSessionResults =
    "UPDATE sessions SET settings_json = $2, summary_json = $3, steps_behind = 0 WHERE sid = $1";
// Each profile field by a statement of its own that names only its column (issue 29).
constexpr const char* kPutDeviceStepLength =
    "INSERT INTO devices (owner, device_id, step_length_m, calibration_json, updated_at_ms) "
    "VALUES ($1, $2, $3, '', $4) ON CONFLICT (owner, device_id) DO UPDATE SET "
    "step_length_m = excluded.step_length_m, updated_at_ms = excluded.updated_at_ms";
constexpr const char* kPutDeviceCalibration =
    "INSERT INTO devices (owner, device_id, step_length_m, calibration_json, updated_at_ms) "
    "VALUES ($1, $2, NULL, $3, $4) ON CONFLICT (owner, device_id) DO UPDATE SET "
    "calibration_json = excluded.calibration_json, updated_at_ms = excluded.updated_at_ms";
constexpr const char* kFindDevice =
    "SELECT step_length_m, calibration_json, updated_at_ms FROM devices "
    "WHERE owner = $1 AND device_id = $2";
// DO NOTHING without a target: a taken id or a taken hash.
constexpr const char* kCreatePushToken =
    "INSERT INTO push_tokens (id, owner, app, label, token_sha256, created_at_ms) "
    "VALUES ($1, $2, $3, $4, $5, $6) ON CONFLICT DO NOTHING";
#define PEDONAV_PUSH_TOKEN_COLUMNS \
  "id, owner, app, label, token_sha256, created_at_ms, revoked_at_ms FROM push_tokens "
constexpr const char* kFindPushToken =
    "SELECT " PEDONAV_PUSH_TOKEN_COLUMNS "WHERE token_sha256 = $1";
constexpr const char* kListPushTokens =
    "SELECT " PEDONAV_PUSH_TOKEN_COLUMNS "WHERE owner = $1 ORDER BY created_at_ms, id";
#undef PEDONAV_PUSH_TOKEN_COLUMNS
constexpr const char* kRevokePushToken =
    "UPDATE push_tokens SET revoked_at_ms = $3 "
    "WHERE owner = $1 AND id = $2 AND revoked_at_ms IS NULL";
constexpr const char* kPutPushRecording =
    "INSERT INTO push_recordings (token_id, device_id, owner, session_id, first_t_ns) "
    "VALUES ($1, $2, $3, $4, $5) ON CONFLICT (token_id, device_id) DO UPDATE SET "
    "owner = excluded.owner, session_id = excluded.session_id, first_t_ns = excluded.first_t_ns";
constexpr const char* kDeletePushRecording =
    "DELETE FROM push_recordings WHERE token_id = $1 AND device_id = $2 AND session_id = $3";
constexpr const char* kListPushRecordings =
    "SELECT token_id, device_id, owner, session_id, first_t_ns FROM push_recordings "
    "ORDER BY token_id, device_id";
constexpr const char* kCreateSchemaVersion =
    "CREATE TABLE IF NOT EXISTS schema_version (version integer NOT NULL)";
constexpr const char* kSchemaVersion = "SELECT version FROM schema_version";
constexpr const char* kInsertSchemaVersion = "INSERT INTO schema_version VALUES (0)";
constexpr const char* kSetSchemaVersion = "UPDATE schema_version SET version = $1";
constexpr const char* kPing = "SELECT 1";
constexpr const char* kBegin = "BEGIN";
constexpr const char* kCommit = "COMMIT";

// BEGIN ... COMMIT, rolled back when destroyed uncommitted (an exception, or a call that decides
// to write nothing).
class Transaction {
 public:
  explicit Transaction(Connection& connection) : connection_(connection) {
    connection_.run(kBegin);
  }
  ~Transaction() {
    if (!committed_ && connection_.ok() && connection_.transaction_status() != PQTRANS_IDLE) {
      try {
        connection_.run("ROLLBACK");
      } catch (const StoreError&) {  // the connection is then discarded
      }
    }
  }
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;

  void commit() {
    connection_.run(kCommit);
    committed_ = true;
  }

 private:
  Connection& connection_;
  bool committed_ = false;
};

// LIMIT and indices are signed 64-bit in SQL; larger values mean "all".
std::int64_t to_sql(std::uint64_t value) {
  constexpr auto kMax = static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max());
  return static_cast<std::int64_t>(std::min(value, kMax));
}

SessionRecord session_row(const Result& rows, int row) {
  return SessionRecord{.id = rows.text(row, 0),
                       .owner = rows.text(row, 1),
                       .device_id = rows.text(row, 2),
                       .name = rows.text(row, 3),
                       .created_at_ms = rows.integer(row, 4),
                       .settings_json = rows.text(row, 5),
                       .summary_json = rows.text(row, 6),
                       .batch_count = rows.integer(row, 7),
                       .sample_count = rows.integer(row, 8),
                       .max_seq = rows.integer(row, 9),
                       .steps_behind = rows.integer(row, 10)};
}

PushTokenRecord push_token_row(const Result& rows, int row) {
  return PushTokenRecord{.id = rows.text(row, 0),
                         .owner = rows.text(row, 1),
                         .app = rows.text(row, 2),
                         .label = rows.text(row, 3),
                         .token_sha256 = rows.text(row, 4),
                         .created_at_ms = rows.integer(row, 5),
                         .revoked_at_ms = rows.optional_integer(row, 6)};
}

BatchRecord batch_row(const Result& rows, int row) {
  return BatchRecord{.seq = rows.integer(row, 0),
                     .sample_count = rows.integer(row, 1),
                     .received_at_ms = rows.integer(row, 2),
                     .payload = rows.text(row, 3)};
}

// The session's integer key; a missing session is an error (the API checks it first).
std::int64_t require_sid(Connection& connection, std::string_view session_id) {
  const Result found = connection.run(kFindSid, Params().text(session_id));
  if (found.rows() == 0) {
    throw StoreError(std::string(connection.operation) + ": no session '" +
                     std::string(session_id) + "'");
  }
  return found.integer(0, 0);
}

void put_step(Connection& connection, std::int64_t sid, const core::Step& step) {
  connection.run(kPutStep, Params()
                               .bigint(sid)
                               .bigint(to_sql(step.index))
                               .bigint(step.t_ns)
                               .float8(step.length_m)
                               .float8(step.heading_rad)
                               .float8(step.position_m.x())
                               .float8(step.position_m.y()));
}

// A track in chunks of at most kChunkPoints, as arrays of their first times and packed points.
struct TrackChunks {
  std::vector<std::int64_t> first_t_ns;
  std::vector<std::string> points;
};
TrackChunks track_chunks(std::span<const core::TrackPoint> points) {
  constexpr std::size_t kChunkPoints = 64;
  TrackChunks chunks;
  std::vector<core::TrackPoint> sorted(points.begin(), points.end());
  std::stable_sort(
      sorted.begin(), sorted.end(),
      [](const core::TrackPoint& a, const core::TrackPoint& b) { return a.t_ns < b.t_ns; });
  const std::span<const core::TrackPoint> in_order(sorted);
  for (std::size_t at = 0; at < in_order.size(); at += kChunkPoints) {
    const std::span<const core::TrackPoint> part =
        in_order.subspan(at, std::min(kChunkPoints, in_order.size() - at));
    chunks.first_t_ns.push_back(part.front().t_ns);
    chunks.points.push_back(pack_track_points(part));
  }
  return chunks;
}

// In time order, in chunks of at most 64 points, as the SQLite store writes them.
void put_track_points(Connection& connection, std::int64_t sid,
                      std::span<const core::TrackPoint> points) {
  const TrackChunks chunks = track_chunks(points);
  for (std::size_t i = 0; i < chunks.points.size(); ++i) {
    connection.run(kPutTrackChunk,
                   Params().bigint(sid).bigint(chunks.first_t_ns[i]).bytea(chunks.points[i]));
  }
}

// One batch's rows by kAppendBatch; false, having written nothing, when the session already has
// its seq. Outside a transaction block the statement commits by itself.
bool insert_batch(Connection& connection, const BatchWrite& batch_write) {
  const BatchRecord& batch = batch_write.batch;
  // One row per index: a statement's ON CONFLICT cannot update a row twice, and the last step
  // of an index is the one kept, as one INSERT after another would keep it.
  std::vector<core::Step> steps;
  for (const core::Step& step : batch_write.new_steps) {
    const auto same = std::find_if(steps.begin(), steps.end(), [&](const core::Step& kept) {
      return kept.index == step.index;
    });
    if (same != steps.end()) {
      *same = step;
    } else {
      steps.push_back(step);
    }
  }
  std::vector<std::int64_t> indices, times;
  std::vector<double> lengths, headings, xs, ys;
  for (const core::Step& step : steps) {
    indices.push_back(to_sql(step.index));
    times.push_back(step.t_ns);
    lengths.push_back(step.length_m);
    headings.push_back(step.heading_rad);
    xs.push_back(step.position_m.x());
    ys.push_back(step.position_m.y());
  }
  const TrackChunks chunks = track_chunks(batch_write.new_track_points);
  const Result counts = connection.run(kAppendBatch, Params()
                                                         .text(batch_write.session_id)
                                                         .bigint(batch.seq)
                                                         .bigint(batch.sample_count)
                                                         .bigint(batch.received_at_ms)
                                                         .bytea(batch.payload)
                                                         .bigint_array(indices)
                                                         .bigint_array(times)
                                                         .float8_array(lengths)
                                                         .float8_array(headings)
                                                         .float8_array(xs)
                                                         .float8_array(ys)
                                                         .bigint_array(chunks.first_t_ns)
                                                         .bytea_array(chunks.points)
                                                         .text(batch_write.summary_json)
                                                         .bigint(batch_write.steps_behind));
  if (counts.integer(0, 0) == 0) {
    throw StoreError(std::string(connection.operation) + ": no session '" + batch_write.session_id +
                     "'");
  }
  return counts.integer(0, 1) == 1;
}

// Brings the database to the latest schema in one transaction, under an advisory lock so that
// replicas starting together migrate it once.
void migrate(Connection& connection) {
  const std::span<const char* const> migrations = postgres_migrations();
  const auto latest = static_cast<std::int64_t>(migrations.size());
  Transaction transaction(connection);
  connection.run(kMigrationLock);
  connection.run(kCreateSchemaVersion);
  Result version_row = connection.run(kSchemaVersion);
  if (version_row.rows() == 0) {
    connection.run(kInsertSchemaVersion);
    version_row = connection.run(kSchemaVersion);
  }
  const std::int64_t version = version_row.integer(0, 0);
  if (version > latest) {
    throw StoreError(std::string(connection.operation) + ": schema version " +
                     std::to_string(version) + " is newer than this build's " +
                     std::to_string(latest));
  }
  if (version == latest) return;
  for (std::int64_t v = version; v < latest; ++v) {
    connection.exec(migrations[static_cast<std::size_t>(v)]);
  }
  connection.run(kSetSchemaVersion, Params().bigint(latest));
  transaction.commit();
}

class PostgresStore final : public Store {
 public:
  explicit PostgresStore(const std::string& uri) : uri_(uri) {
    auto connection = std::make_unique<Connection>(uri_, "open postgresql");
    migrate(*connection);
    idle_.push_back(std::move(connection));
    open_ = 1;
  }

  bool create_session(const SessionRecord& session) override {
    return write("create_session", [&](Connection& connection) {
      const Result inserted = connection.run(kInsertSession, Params()
                                                                 .text(session.id)
                                                                 .text(session.owner)
                                                                 .text(session.device_id)
                                                                 .bytea(session.name)
                                                                 .bigint(session.created_at_ms)
                                                                 .text(session.settings_json)
                                                                 .text(session.summary_json)
                                                                 .bigint(session.batch_count)
                                                                 .bigint(session.sample_count)
                                                                 .bigint(session.max_seq)
                                                                 .bigint(session.steps_behind));
      return inserted.changes() == 1;
    });
  }

  std::optional<SessionRecord> find_session(std::string_view owner, std::string_view id) override {
    return read("find_session", [&](Connection& connection) {
      const Result rows = connection.run(kFindSession, Params().text(id).text(owner));
      return rows.rows() == 0 ? std::nullopt : std::optional(session_row(rows, 0));
    });
  }

  std::vector<SessionRecord> list_sessions(std::string_view owner, std::size_t limit,
                                           std::optional<std::string> before_id) override {
    return read("list_sessions", [&](Connection& connection) {
      Params params;
      params.text(owner).bigint(to_sql(limit));
      if (before_id) params.text(*before_id);
      const Result rows = connection.run(before_id ? kListSessionsBefore : kListSessions, params);
      std::vector<SessionRecord> sessions;
      for (int row = 0; row < rows.rows(); ++row) sessions.push_back(session_row(rows, row));
      return sessions;
    });
  }

  std::int64_t count_sessions(std::string_view owner) override {
    return read("count_sessions", [&](Connection& connection) {
      return connection.run(kCountSessions, Params().text(owner)).integer(0, 0);
    });
  }

  bool delete_session(std::string_view owner, std::string_view id) override {
    return write("delete_session", [&](Connection& connection) {
      return connection.run(kDeleteSession, Params().text(id).text(owner)).changes() == 1;
    });
  }

  bool append_batch(const BatchWrite& batch_write) override {
    return write("append_batch",
                 [&](Connection& connection) { return insert_batch(connection, batch_write); });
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
      return connection.run(kHasBatch, Params().text(session_id).bigint(seq)).rows() > 0;
    });
  }

  std::optional<BatchRecord> load_batch(std::string_view session_id, std::int64_t seq) override {
    return read("load_batch", [&](Connection& connection) {
      const Result rows = connection.run(kLoadBatch, Params().text(session_id).bigint(seq));
      return rows.rows() == 0 ? std::nullopt : std::optional(batch_row(rows, 0));
    });
  }

  std::vector<std::int64_t> batch_seqs(std::string_view session_id) override {
    return read("batch_seqs", [&](Connection& connection) {
      const Result rows = connection.run(kBatchSeqs, Params().text(session_id));
      std::vector<std::int64_t> seqs;
      for (int row = 0; row < rows.rows(); ++row) seqs.push_back(rows.integer(row, 0));
      return seqs;
    });
  }

  std::vector<BatchRecord> load_batches(std::string_view session_id) override {
    return read("load_batches", [&](Connection& connection) {
      const Result rows = connection.run(kLoadBatches, Params().text(session_id));
      std::vector<BatchRecord> batches;
      for (int row = 0; row < rows.rows(); ++row) batches.push_back(batch_row(rows, row));
      return batches;
    });
  }

  std::vector<core::Step> load_steps(std::string_view session_id, std::uint64_t since_index,
                                     std::size_t limit) override {
    return read("load_steps", [&](Connection& connection) {
      const Result rows = connection.run(
          kLoadSteps, Params().text(session_id).bigint(to_sql(since_index)).bigint(to_sql(limit)));
      std::vector<core::Step> steps;
      for (int row = 0; row < rows.rows(); ++row) {
        core::Step step;
        step.index = static_cast<std::uint64_t>(rows.integer(row, 0));
        step.t_ns = rows.integer(row, 1);
        step.length_m = rows.real(row, 2);
        step.heading_rad = rows.real(row, 3);
        step.position_m = {rows.real(row, 4), rows.real(row, 5)};
        steps.push_back(step);
      }
      return steps;
    });
  }

  std::vector<core::TrackPoint> load_track(std::string_view session_id, std::int64_t since_t_ns,
                                           std::size_t limit) override {
    return read("load_track", [&](Connection& connection) {
      std::vector<core::TrackPoint> track;
      const Result found = connection.run(kFindSid, Params().text(session_id));
      if (found.rows() == 0 || limit == 0) return track;
      const std::int64_t chunk_limit = to_sql(limit) == std::numeric_limits<std::int64_t>::max()
                                           ? to_sql(limit)
                                           : to_sql(limit) + 1;
      const Result chunks = connection.run(
          kLoadTrackChunks,
          Params().bigint(found.integer(0, 0)).bigint(since_t_ns).bigint(chunk_limit));
      for (int row = 0; row < chunks.rows() && track.size() < limit; ++row) {
        const std::int64_t after_t_ns = track.empty() ? since_t_ns : track.back().t_ns;
        if (!unpack_track_points(chunks.bytes(row, 0), after_t_ns, limit, track)) {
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
      connection.run(kUpdateSessionSummary, Params().bigint(sid).text(summary_json));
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
      connection.run(kDeleteSteps, Params().bigint(sid));
      connection.run(kDeleteTrack, Params().bigint(sid));
      for (const core::Step& step : steps) put_step(connection, sid, step);
      put_track_points(connection, sid, track);
      connection.run(kUpdateSessionResults,
                     Params().bigint(sid).text(settings_json).text(summary_json));
      transaction.commit();
    });
  }

  void put_device_step_length(std::string_view owner, std::string_view device_id,
                              double step_length_m, std::int64_t updated_at_ms) override {
    write("put_device_step_length", [&](Connection& connection) {
      connection.run(
          kPutDeviceStepLength,
          Params().text(owner).text(device_id).float8(step_length_m).bigint(updated_at_ms));
    });
  }

  void put_device_calibration(std::string_view owner, std::string_view device_id,
                              const std::string& calibration_json,
                              std::int64_t updated_at_ms) override {
    write("put_device_calibration", [&](Connection& connection) {
      connection.run(
          kPutDeviceCalibration,
          Params().text(owner).text(device_id).text(calibration_json).bigint(updated_at_ms));
    });
  }

  std::optional<DeviceRecord> find_device(std::string_view owner,
                                          std::string_view device_id) override {
    return read("find_device", [&](Connection& connection) {
      const Result rows = connection.run(kFindDevice, Params().text(owner).text(device_id));
      if (rows.rows() == 0) return std::optional<DeviceRecord>();
      return std::optional(DeviceRecord{.owner = std::string(owner),
                                        .device_id = std::string(device_id),
                                        .step_length_m = rows.optional_real(0, 0),
                                        .calibration_json = rows.text(0, 1),
                                        .updated_at_ms = rows.integer(0, 2)});
    });
  }

  bool create_push_token(const PushTokenRecord& token) override {
    return write("create_push_token", [&](Connection& connection) {
      return connection
                 .run(kCreatePushToken, Params()
                                            .text(token.id)
                                            .text(token.owner)
                                            .text(token.app)
                                            .bytea(token.label)
                                            .text(token.token_sha256)
                                            .bigint(token.created_at_ms))
                 .changes() == 1;
    });
  }

  std::optional<PushTokenRecord> find_push_token(std::string_view token_sha256) override {
    return read("find_push_token", [&](Connection& connection) {
      const Result rows = connection.run(kFindPushToken, Params().text(token_sha256));
      return rows.rows() == 0 ? std::nullopt : std::optional(push_token_row(rows, 0));
    });
  }

  std::vector<PushTokenRecord> list_push_tokens(std::string_view owner) override {
    return read("list_push_tokens", [&](Connection& connection) {
      const Result rows = connection.run(kListPushTokens, Params().text(owner));
      std::vector<PushTokenRecord> tokens;
      for (int row = 0; row < rows.rows(); ++row) tokens.push_back(push_token_row(rows, row));
      return tokens;
    });
  }

  bool revoke_push_token(std::string_view owner, std::string_view id,
                         std::int64_t now_ms) override {
    return write("revoke_push_token", [&](Connection& connection) {
      return connection.run(kRevokePushToken, Params().text(owner).text(id).bigint(now_ms))
                 .changes() == 1;
    });
  }

  void put_push_recording(const PushRecordingRecord& recording) override {
    write("put_push_recording", [&](Connection& connection) {
      connection.run(kPutPushRecording, Params()
                                            .text(recording.token_id)
                                            .text(recording.device_id)
                                            .text(recording.owner)
                                            .text(recording.session_id)
                                            .optional_bigint(recording.first_t_ns));
    });
  }

  void delete_push_recording(std::string_view token_id, std::string_view device_id,
                             std::string_view session_id) override {
    write("delete_push_recording", [&](Connection& connection) {
      connection.run(kDeletePushRecording,
                     Params().text(token_id).text(device_id).text(session_id));
    });
  }

  std::vector<PushRecordingRecord> list_push_recordings() override {
    return read("list_push_recordings", [&](Connection& connection) {
      const Result rows = connection.run(kListPushRecordings);
      std::vector<PushRecordingRecord> recordings;
      for (int row = 0; row < rows.rows(); ++row) {
        recordings.push_back({.token_id = rows.text(row, 0),
                              .device_id = rows.text(row, 1),
                              .owner = rows.text(row, 2),
                              .session_id = rows.text(row, 3),
                              .first_t_ns = rows.optional_integer(row, 4)});
      }
      return recordings;
    });
  }

  bool ping() override {
    try {
      return read("ping", [](Connection& connection) { return connection.run(kPing).rows() == 1; });
    } catch (const StoreError&) {
      return false;
    }
  }

 private:
  // A connection taken from the pool for one call: put back when the call ends, unless the server
  // dropped it.
  class Lease {
   public:
    Lease(PostgresStore& store, std::unique_ptr<Connection> connection)
        : store_(store), connection_(std::move(connection)) {}
    ~Lease() { store_.give_back(std::move(connection_)); }
    Lease(const Lease&) = delete;
    Lease& operator=(const Lease&) = delete;
    Connection& connection() { return *connection_; }

   private:
    PostgresStore& store_;
    std::unique_ptr<Connection> connection_;
  };

  // Runs fn on a pooled connection. A read that finds its connection lost (the server went away
  // since the check in take()) runs once more on a new one.
  template <typename Fn>
  std::invoke_result_t<Fn&, Connection&> read(std::string_view operation, Fn&& fn) {
    for (int attempt = 0;; ++attempt) {
      Lease lease = take(operation);
      lease.connection().operation = operation;
      try {
        return fn(lease.connection());
      } catch (const StoreError&) {
        if (lease.connection().ok() || attempt > 0) throw;
      }
    }
  }

  // A write is never retried here: when the connection is lost while it runs, it may have
  // committed, and only the caller's retry (a batch's seq) can tell.
  template <typename Fn>
  std::invoke_result_t<Fn&, Connection&> write(std::string_view operation, Fn&& fn) {
    Lease lease = take(operation);
    lease.connection().operation = operation;
    return fn(lease.connection());
  }

  Lease take(std::string_view operation) {
    {
      std::unique_lock lock(mutex_);
      while (true) {
        idle_or_room_.wait(lock, [this] { return !idle_.empty() || open_ < kMaxConnections; });
        if (idle_.empty()) break;
        std::unique_ptr<Connection> connection = std::move(idle_.back());
        idle_.pop_back();
        if (connection->still_open()) return Lease(*this, std::move(connection));
        --open_;  // closed here, under the mutex: the socket is gone already
      }
      ++open_;
    }
    try {
      return Lease(*this, std::make_unique<Connection>(uri_, operation));
    } catch (...) {
      give_back(nullptr);
      throw;
    }
  }

  // A lost (or never opened) connection is closed, and makes room for a new one.
  void give_back(std::unique_ptr<Connection> connection) {
    std::unique_ptr<Connection> closing;  // closed after the mutex is released
    {
      const std::lock_guard lock(mutex_);
      if (connection && connection->ok() && connection->transaction_status() == PQTRANS_IDLE) {
        idle_.push_back(std::move(connection));
      } else {
        closing = std::move(connection);
        --open_;
      }
    }
    idle_or_room_.notify_one();
  }

  const std::string uri_;
  std::mutex mutex_;
  std::condition_variable idle_or_room_;
  std::vector<std::unique_ptr<Connection>> idle_;
  std::size_t open_ = 0;  // idle or leased
};

}  // namespace

std::unique_ptr<Store> open_postgres_store(const std::string& uri) {
  return std::make_unique<PostgresStore>(uri);
}

}  // namespace pedonav::storage
