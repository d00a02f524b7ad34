#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "core/pipeline.h"
#include "core/step_positioner.h"

namespace pedonav::storage {

// A session as stored. Documents the API owns (settings, summary, status) are kept as JSON text:
// the store does not interpret them.
struct SessionRecord {
  std::string id;
  std::string owner;  // the API key's id that created it; "" when the server runs without keys
  std::string device_id;
  std::string name;
  std::int64_t created_at_ms = 0;  // Unix time
  std::string settings_json;       // as given at creation or by the last re-processing
  std::string summary_json;        // the latest summary, rewritten with every batch
  std::int64_t batch_count = 0;
  std::int64_t sample_count = 0;
  std::int64_t max_seq = -1;  // highest client sequence number accepted, -1 before the first
  // The session's latest steps that have no row yet (BatchWrite::steps_behind): load_steps lacks
  // them until the session writes them (append_results or replace_results).
  std::int64_t steps_behind = 0;
};

// One client batch as received: the canonical samples packed by the API layer (opaque here).
struct BatchRecord {
  std::int64_t seq = 0;
  std::int64_t sample_count = 0;
  std::int64_t received_at_ms = 0;
  std::string payload;  // BLOB
};

// What one accepted batch changes, written in one transaction: the raw batch, the track points it
// produced, the steps written with it, and the session's new summary and counters.
struct BatchWrite {
  std::string session_id;
  BatchRecord batch;
  // Steps may lag: those of a few batches are written together, and `steps_behind` says how many
  // of the session's latest steps are still without a row after this write.
  std::vector<core::Step> new_steps;
  std::int64_t steps_behind = 0;
  std::vector<core::TrackPoint> new_track_points;
  std::string summary_json;
};

// A device's profile: a step length from a calibration walk and sensor K and b, either optional.
struct DeviceRecord {
  std::string owner;
  std::string device_id;
  std::optional<double> step_length_m;
  std::string calibration_json;  // "" when none
  std::int64_t updated_at_ms = 0;
};

// A push token (a secret a phone app puts in a URL): only its SHA-256 (hex) is kept.
struct PushTokenRecord {
  std::string id;
  std::string owner;
  std::string app;  // "sensorlogger"
  std::string label;
  std::string token_sha256;
  std::int64_t created_at_ms = 0;
  std::optional<std::int64_t> revoked_at_ms;
};

// The recording a phone app's device is pushing (service/push_service.h), one per token and
// device: a restarted server knows the recordings still open and ends each when it falls silent.
struct PushRecordingRecord {
  std::string token_id;
  std::string device_id;
  std::string owner;
  std::string session_id;                  // the public id of its session
  std::optional<std::int64_t> first_t_ns;  // its earliest sample time so far, none before one
};

// The storage failed (disk full, I/O error, locked beyond the busy timeout): the request can be
// retried later; nothing of it was written.
class StoreError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Sessions, their raw batches, steps and track points, and device profiles. Every method is one
// transaction; implementations are safe to call from several threads. Everything is scoped by
// owner: a session of another owner does not exist for the caller.
class Store {
 public:
  virtual ~Store() = default;

  // False when a session with this id already exists (for any owner).
  virtual bool create_session(const SessionRecord& session) = 0;
  virtual std::optional<SessionRecord> find_session(std::string_view owner,
                                                    std::string_view id) = 0;
  // Newest first (created_at_ms, then id, descending); `before_id` continues a previous page
  // after that session.
  virtual std::vector<SessionRecord> list_sessions(std::string_view owner, std::size_t limit,
                                                   std::optional<std::string> before_id) = 0;
  virtual std::int64_t count_sessions(std::string_view owner) = 0;
  // Removes the session with its batches, steps and track points. False when there was none.
  virtual bool delete_session(std::string_view owner, std::string_view id) = 0;

  // False (and nothing written) when the session already has a batch with this seq.
  virtual bool append_batch(const BatchWrite& write) = 0;
  // Several batches in one transaction (an uploaded recording): all of them, or (false, nothing
  // written) none when the session already has one of their seqs.
  virtual bool append_batches(std::span<const BatchWrite> writes) = 0;
  virtual bool has_batch(std::string_view session_id, std::int64_t seq) = 0;
  // One raw batch, to compare a retry with what was stored.
  virtual std::optional<BatchRecord> load_batch(std::string_view session_id, std::int64_t seq) = 0;
  virtual std::vector<std::int64_t> batch_seqs(std::string_view session_id) = 0;  // ascending
  // All raw batches in seq order, to replay the session.
  virtual std::vector<BatchRecord> load_batches(std::string_view session_id) = 0;

  // Steps with index >= since_index, ascending, at most limit.
  virtual std::vector<core::Step> load_steps(std::string_view session_id, std::uint64_t since_index,
                                             std::size_t limit) = 0;
  // Track points with t_ns > since_t_ns, ascending, at most limit. Each call that writes points
  // (append_batch, append_results) must give them after every point the session already has, as
  // a pipeline makes them; within one call their order does not matter. A point at or before one
  // already returned is skipped.
  virtual std::vector<core::TrackPoint> load_track(std::string_view session_id,
                                                   std::int64_t since_t_ns, std::size_t limit) = 0;

  // Results that arrive without a batch (the samples held back for the other sensor, released
  // when a session ends; the steps behind): appends steps and track points and rewrites the
  // summary, in one transaction. The steps complete the session's: steps_behind becomes 0.
  // Throws StoreError when the session does not exist.
  virtual void append_results(std::string_view session_id, const std::vector<core::Step>& steps,
                              const std::vector<core::TrackPoint>& track,
                              const std::string& summary_json) = 0;

  // Re-processing: replaces every step and track point of the session, its settings and summary,
  // keeping its raw batches; steps_behind becomes 0.
  virtual void replace_results(std::string_view session_id, const std::string& settings_json,
                               const std::vector<core::Step>& steps,
                               const std::vector<core::TrackPoint>& track,
                               const std::string& summary_json) = 0;

  // Each sets one field of the owner's device profile (creating the profile), leaving the other as
  // stored, in one statement: a calibration and a step length stored at the same time both stay.
  virtual void put_device_step_length(std::string_view owner, std::string_view device_id,
                                      double step_length_m, std::int64_t updated_at_ms) = 0;
  virtual void put_device_calibration(std::string_view owner, std::string_view device_id,
                                      const std::string& calibration_json,
                                      std::int64_t updated_at_ms) = 0;
  virtual std::optional<DeviceRecord> find_device(std::string_view owner,
                                                  std::string_view device_id) = 0;

  // False when the id or the hash is taken.
  virtual bool create_push_token(const PushTokenRecord& token) = 0;
  virtual std::optional<PushTokenRecord> find_push_token(std::string_view token_sha256) = 0;
  virtual std::vector<PushTokenRecord> list_push_tokens(
      std::string_view owner) = 0;  // oldest first
  // Marks the owner's token revoked at `now_ms`; false when it has none of that id or it was.
  virtual bool revoke_push_token(std::string_view owner, std::string_view id,
                                 std::int64_t now_ms) = 0;

  // Replaces the token's device's recording.
  virtual void put_push_recording(const PushRecordingRecord& recording) = 0;
  // Removes the token's device's recording if it is still that of `session_id`.
  virtual void delete_push_recording(std::string_view token_id, std::string_view device_id,
                                     std::string_view session_id) = 0;
  virtual std::vector<PushRecordingRecord> list_push_recordings() = 0;

  // A cheap query that succeeds when the database answers (for /readyz).
  virtual bool ping() = 0;
};

// SQLite in WAL mode at `path` (created if missing, migrated to the current schema). Throws
// StoreError when the file cannot be opened or migrated.
std::unique_ptr<Store> open_sqlite_store(const std::string& path);

}  // namespace pedonav::storage
