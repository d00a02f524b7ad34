#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

#include "core/pipeline.h"
#include "formats/batch_codec.h"
#include "formats/plausibility.h"
#include "formats/track_json.h"
#include "service/batch_times.h"
#include "service/seq_ranges.h"
#include "service/session_info.h"
#include "service/session_settings.h"
#include "storage/store.h"

namespace pedonav::service {

// The ids a client chooses, as regular expressions: the service validates them with these and the
// HTTP routes match them, so an id accepted in a body is always reachable by its URL.
inline constexpr const char* kSessionIdPattern = "[A-Za-z0-9_-]{1,64}";
inline constexpr const char* kDeviceIdPattern = "[A-Za-z0-9_.:-]{1,128}";

struct ServiceLimits {
  std::size_t max_samples_per_batch = 50'000;  // ~2 minutes of 200 Hz accelerometer + gyroscope
  std::size_t max_sessions_per_owner = 10'000;
  std::size_t upload_batch_samples = 1'000;  // an uploaded recording is stored in batches of this
  // A session in memory that nothing has touched for this long leaves it (its pipeline, its
  // latest steps and their trajectory text); the store answers its reads, and its next batch
  // replays it. Without this every session ever fed stayed until the server stopped.
  std::int64_t unload_idle_ms = 300'000;
  // A session in memory keeps its latest steps (this many, up to a sixteenth more) for pages and
  // event streams; the store answers pages of older ones (a 1-hour trajectory from memory takes
  // ~1.2 ms, from the store ~8-10). 8,192 steps are ~75 minutes of walking in at most 442 KB:
  // without a bound a session being fed grew by ~0.3 MB an hour.
  std::size_t resident_steps = 8192;
  // A batch may start at most this long after the session's latest sample, and its own samples lie
  // at most this far apart: a phone whose clock jumps gets 422 for that batch alone, where its
  // samples would otherwise be stored and every later batch refused as "earlier than the last".
  std::int64_t max_time_jump_ns = 600'000'000'000;  // 10 minutes
};

// The acknowledgement of one batch, sent once it is committed.
struct IngestAck {
  std::int64_t seq = 0;
  bool duplicate = false;  // a retry of a stored batch: applied once, acknowledged again
  std::uint64_t steps = 0;
  std::size_t accepted_samples = 0;
  std::size_t duplicate_timestamps = 0;  // repeated timestamps the batch codec dropped
  std::size_t new_steps = 0;
  double distance_m = 0.0;
  Eigen::Vector2d position_m = Eigen::Vector2d::Zero();
  std::uint64_t late_samples = 0;
  std::vector<std::int64_t> missing_seqs;  // the first ones
  std::int64_t missing_count = 0;
  std::vector<std::string> warnings;  // the samples' units in doubt (formats::UnitWatch)
};

// A session's steps after a wait for new ones (Server-Sent Events).
struct StepUpdate {
  std::vector<core::Step> steps;  // index >= the requested one
  bool ended = false;             // the session will produce no more steps
  // The session's results were recomputed (a gap fill, a reprocess) since the generation the
  // waiter knew, changing steps from this index on, below the one it asked for: those it has are
  // out of date, and it starts again from here (no steps come with it).
  std::optional<std::uint64_t> reset_from_index;
  std::uint64_t generation = 0;  // of the session's results: the waiter's next known_generation
};

// Sessions, batch ingest and results: everything the HTTP API does, transport-neutral; it answers
// with the types of service/session_info.h and refuses with ServiceError. A session
// being fed lives in memory as a core::Pipeline; the store holds its raw batches, track points
// and summary, written in one transaction per batch, and its steps but the latest few
// (kStepsWrittenTogether), so that after a restart the session is rebuilt by replaying its
// batches in sequence order and continues bit for bit (the replay writes the steps behind). Batches
// are processed in sequence order, each merged across sensors by time: a batch that fills a gap
// must fit in time between its neighbours, and the session is recomputed with it before it is
// stored. A batch is applied whole or refused whole (batch_times.h), and none may drop samples of
// another (refused with 422 when the merger would count them late). Thread-safe: one mutex per
// session, so phones never wait for each other except on the store.
class SessionService {
 public:
  // now_ms: the wall clock, for the times stored; idle_clock_ms: a monotonic clock, for how long a
  // session has been idle (a wall clock set forward would unload every session at once).
  SessionService(storage::Store& store, ServiceLimits limits, std::function<std::int64_t()> now_ms,
                 std::function<std::int64_t()> idle_clock_ms = steady_clock_ms);
  static std::int64_t steady_clock_ms();

  // The session, and whether this call created it (false: an idempotent PUT of an existing id).
  struct Created {
    bool created = false;
    SessionInfo session;
  };
  Created create_session(const std::string& owner, const nlohmann::json& body,
                         std::optional<std::string> id);
  SessionInfo get_session(const std::string& owner, const std::string& id);
  SessionPage list_sessions(const std::string& owner, std::size_t limit,
                            std::optional<std::string> cursor);
  void delete_session(const std::string& owner, const std::string& id);

  // kAccept: a clock jump ahead is taken as a gap (ServiceLimits::max_time_jump_ns does not
  // apply), for a source whose clock is the wall clock (Sensor Logger's epoch times): a step of
  // it moves every later message, so refusing one would refuse them all.
  enum class TimeJumps { kRefuse, kAccept };
  IngestAck ingest_batch(const std::string& owner, const std::string& id, std::string_view body,
                         formats::BatchEncoding encoding = formats::BatchEncoding::kJson,
                         TimeJumps jumps = TimeJumps::kRefuse);
  // A whole recording (already imported): stored as batches, then the session is ended.
  SessionInfo upload_recording(const std::string& owner, const std::string& id,
                               std::vector<core::Sample> samples);
  // No more batches: releases the samples held for the other sensor and ends the session.
  SessionInfo end_session(const std::string& owner, const std::string& id);
  SessionInfo reprocess(const std::string& owner, const std::string& id,
                        const nlohmann::json& body);

  std::vector<core::Step> steps(const std::string& owner, const std::string& id,
                                std::uint64_t since_index, std::size_t limit);
  // The trajectory page from since_index on as JSON (formats::trajectory_page_json). A session in
  // memory keeps its points written since its first page was asked for: a page is then a copy.
  std::string trajectory_json(const std::string& owner, const std::string& id,
                              std::uint64_t since_index, std::size_t limit);
  std::vector<core::TrackPoint> track(const std::string& owner, const std::string& id,
                                      std::int64_t since_t_ns, std::size_t limit);
  // The step signal over [from_t_ns, to_t_ns] (the paper's picture 1), replayed from the stored
  // raw batches: per accelerometer sample the calibrated magnitude, the smoothed magnitude the
  // step detector sees and the levels it compares it with (the fixed T, or the adaptive band
  // μ + k·σ to arm and μ − h·σ for a step), and the steps in the window. from_t_ns empty: the first
  // accelerometer sample; to_t_ns empty: default_window_ns after from_t_ns.
  SignalWindow signal(const std::string& owner, const std::string& id,
                      std::optional<std::int64_t> from_t_ns, std::optional<std::int64_t> to_t_ns,
                      std::int64_t default_window_ns);
  std::optional<Anchor> anchor(const std::string& owner, const std::string& id);

  StepLengthCalibration calibrate_step_length(const std::string& owner, const std::string& id,
                                              const nlohmann::json& body);
  DeviceProfile get_device(const std::string& owner, const std::string& device_id);
  DeviceProfile put_device_calibration(const std::string& owner, const std::string& device_id,
                                       const nlohmann::json& body);
  CalibrationEstimate estimate_device_calibration(const std::string& owner,
                                                  const std::string& device_id,
                                                  std::string_view body, bool store);

  // Blocks until the session has a step with index >= since_index, ends, the service shuts down
  // or the timeout passes.
  StepUpdate wait_for_steps(const std::string& owner, const std::string& id,
                            std::uint64_t since_index, std::chrono::milliseconds timeout,
                            std::optional<std::uint64_t> known_generation = std::nullopt);
  // Sessions held in memory (being fed, read or waited on, or idle for less than
  // ServiceLimits::unload_idle_ms).
  std::size_t resident_sessions();
  // Gap fills recomputed so far: from a checkpoint near the fill, and from the session's start.
  struct FillReplays {
    std::uint64_t from_checkpoint = 0;
    std::uint64_t from_start = 0;
  };
  FillReplays fill_replays() const { return {fills_from_checkpoint_, fills_from_start_}; }
  // Wakes every waiter, later waits return at once; and writes the steps of each session in memory
  // that have no row yet (batches still accepted after it may leave more: their load writes them).
  void shutdown();
  bool is_shutting_down() const;

 private:
  // A retried batch comes back within seconds: a fill replays at most ~kCheckpointsKept ×
  // kCheckpointBatches batches unless it is older.
  static constexpr std::int64_t kCheckpointBatches = 16;
  static constexpr std::size_t kCheckpointsKept = 2;
  // A session's state after the batches up to after_seq (Live::checkpoints).
  struct Checkpoint {
    std::int64_t after_seq = 0;
    core::Pipeline pipeline;  // its steps forgotten: the session's own steps have them
    formats::UnitWatch units;
  };
  struct Live {
    std::mutex mutex;
    std::condition_variable changed;
    bool loaded = false;
    bool evicted = false;  // dropped from the map after a failed write; callers take a new one
    storage::SessionRecord record;
    ResolvedSettings settings;
    std::optional<core::Pipeline> pipeline;
    // Of pipeline->step_count(), those with a row in the store; the rest (fewer than
    // kStepsWrittenTogether, always among the pipeline's kept steps) wait for a later write.
    std::uint64_t stored_steps = 0;
    formats::TrajectoryPointsText points_text;  // of the pipeline's steps, once a page is read
    SeqRanges seqs;                             // received
    SensorSpans accepted;                       // of every batch received
    // The generation of the session's steps: a new one (from generations_) at each load and each
    // recomputation, and of the latest kRecomputationsKept recomputations the first step index
    // each changed; a waiter that knew a generation from known_from_generation on learns the
    // earliest change since, one that knew another is told all changed.
    std::uint64_t generation = 0;
    std::uint64_t known_from_generation = 0;
    std::deque<std::pair<std::uint64_t, std::uint64_t>> recomputed;  // (generation, first index)
    // The pipeline after every kCheckpointBatches-th batch received in order, without its steps
    // (the latest kCheckpointsKept), so that a gap fill replays the batches after the nearest one
    // before it rather than the whole session. A fill drops those after it: they lack it.
    std::deque<Checkpoint> checkpoints;
    std::int64_t batches_since_checkpoint = 0;
    formats::UnitWatch units;  // the first seconds of each sensor against the units promised
    bool ended = false;
    std::atomic<std::int64_t> last_used_ms = 0;  // idle_clock_ms_ at the latest request for it
  };

  // A loaded session, locked for the caller.
  struct Locked {
    std::shared_ptr<Live> session;
    std::unique_lock<std::mutex> lock;
    Live* operator->() const { return session.get(); }
  };

  Locked acquire(const std::string& owner, const std::string& id);
  // What a sweep of the idle sessions leaves to do once sessions_mutex_ is released: free the
  // sessions it took out of memory (that takes time), and write the steps behind of those it kept
  // for that reason, so that the next sweep takes them too. Both happen when this is destroyed.
  class Unloaded {
   public:
    Unloaded() = default;
    Unloaded(Unloaded&&) = default;
    Unloaded& operator=(Unloaded&&) = default;
    ~Unloaded();

   private:
    friend class SessionService;
    const SessionService* service_ = nullptr;
    std::vector<std::shared_ptr<Live>> freed_;
    std::vector<std::shared_ptr<Live>> to_store_;
  };
  // Takes out of sessions_ the sessions no request holds and none has used for unload_idle_ms, at
  // most once a second, and marks `used` (if any) as used now. The caller holds sessions_mutex_
  // and destroys what this returns after releasing it.
  [[nodiscard]] Unloaded note_use_locked(Live* used);
  // The page of steps from since_index, at most `limit`, of a session in memory: `read` gets it
  // under the session's lock as the position of its first step and the count. False when the
  // session is not in memory (the store answers).
  using ResidentPageReader = std::function<void(Live&, std::size_t first, std::size_t count)>;
  bool read_resident_page(const std::string& owner, const std::string& key,
                          std::uint64_t since_index, std::size_t limit,
                          const ResidentPageReader& read);
  void load(Live& live, const std::string& owner, const std::string& id);
  // Lets the pipeline forget all but the latest resident_steps steps once it holds a sixteenth
  // more; never one without a row in the store.
  void trim_steps(Live& live) const;
  // The latest steps without a row in the store, and how many.
  static std::vector<core::Step> unstored_steps(const Live& live);
  static std::uint64_t unstored_count(const Live& live);
  // Writes them (the caller holds the session's lock): for an idle session before it leaves
  // memory, and for every session when the server stops. Throws storage::StoreError.
  void write_steps_behind(Live& live) const;
  void rebuild(Live& live);
  // Resets the session's pipeline and what it has received to these batches, in their order.
  void replay(Live& live, const std::vector<storage::BatchRecord>& batches);
  // Drops a session whose pipeline may be ahead of the store; the next request reloads it.
  void evict(Live& live, const std::string& id);
  IngestAck ingest_locked(Live& live, const formats::ParsedBatch& batch,
                          TimeJumps jumps = TimeJumps::kRefuse);
  // The results of the session with a gap's fill (with_fill: every stored batch and the fill at
  // `seq`): the session's pipeline and units become the recomputed ones, replayed from the nearest
  // checkpoint before the fill (or from the start), and every step and track point is returned.
  struct Recomputed {
    std::vector<core::Step> steps;
    std::vector<core::TrackPoint> track;
    std::uint64_t unchanged_steps = 0;  // those before the checkpoint replayed from
  };
  Recomputed recompute_with_fill(Live& live, const std::vector<storage::BatchRecord>& with_fill,
                                 std::int64_t seq);
  // After a batch received in order and stored: a checkpoint every kCheckpointBatches.
  static void note_in_order(Live& live, std::int64_t seq);
  // A retry of a stored seq must carry the same samples (compared in time order): else 409.
  void require_same_batch(const Live& live, std::int64_t seq, const std::string& payload);
  // The session's stored batches with a gap's fill in its place, once the fill fits between its
  // neighbours in time (else 422).
  std::vector<storage::BatchRecord> batches_with_fill(const Live& live, std::int64_t seq,
                                                      const SensorSpans& spans,
                                                      const std::string& payload);
  // After a recomputation that may have changed steps from first_index on (the caller notifies).
  void note_recomputed(Live& live, std::uint64_t first_index);
  // 422 when feeding the batch made the merger drop samples (the caller evicts the session).
  static void refuse_if_late(const Live& live, std::uint64_t late_before);
  IngestAck session_ack(const Live& live, std::int64_t seq) const;
  void finish_locked(Live& live);
  SessionResult result(const Live& live) const;
  // The result as the store keeps it (summary_json).
  std::string stored_result(const Live& live) const;
  std::optional<storage::DeviceRecord> device(const std::string& owner,
                                              const std::string& device_id);
  DeviceProfile store_calibration(const std::string& owner, const std::string& device_id,
                                  const core::Calibration& calibration);

  storage::Store& store_;
  ServiceLimits limits_;
  std::function<std::int64_t()> now_ms_;
  std::function<std::int64_t()> idle_clock_ms_;
  std::mutex sessions_mutex_;
  std::unordered_map<std::string, std::shared_ptr<Live>> sessions_;  // by storage key (owner~id)
  std::int64_t last_unload_ms_ = 0;                                  // guarded by sessions_mutex_
  std::atomic<bool> shutting_down_ = false;
  std::atomic<std::uint64_t> generations_;  // the latest handed out (Live::generation)
  // A calibration estimate that keeps what it cannot estimate reads the stored calibration and
  // writes it back whole: serialised with PUT /calibration (one process; replicas would need a
  // compare-and-set in the store).
  std::mutex calibrations_mutex_;
  std::atomic<std::uint64_t> fills_from_checkpoint_ = 0;
  std::atomic<std::uint64_t> fills_from_start_ = 0;
};

}  // namespace pedonav::service
