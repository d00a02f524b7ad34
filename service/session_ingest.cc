// SessionService: batches and uploaded recordings into a session's pipeline, in sequence order,
// each committed with its track points and summary before it is acknowledged; its steps go with
// the batch that leaves kStepsWrittenTogether without a row.
#include <algorithm>
#include <new>

#include "core/stream_merger.h"
#include "formats/batch_codec.h"
#include "service/service_error.h"
#include "service/session_internals.h"
#include "service/session_service.h"

namespace pedonav::service {
namespace {

bool same_step(const core::Step& a, const core::Step& b) {
  return a.index == b.index && a.t_ns == b.t_ns && a.length_m == b.length_m &&
         a.heading_rad == b.heading_rad && a.position_m == b.position_m;
}

// The first step index a recomputation changed: `kept` (the latest steps before it, of `count`)
// against `all` (every step after it, index = position). Positions accumulate, so a step that
// stayed the same had every step before it the same; when the oldest kept one changed, so may
// have those before it, which are no longer in memory to compare: 0.
std::uint64_t first_changed_step(const std::vector<core::Step>& kept, std::uint64_t count,
                                 const std::vector<core::Step>& all) {
  for (std::size_t i = 0; i < kept.size(); ++i) {
    const std::uint64_t index = kept[i].index;
    if (index >= all.size() || !same_step(kept[i], all[index])) return i == 0 ? 0 : index;
  }
  return std::min<std::uint64_t>(count, all.size());
}

}  // namespace

IngestAck SessionService::ingest_batch(const std::string& owner, const std::string& id,
                                       std::string_view body, formats::BatchEncoding encoding,
                                       TimeJumps jumps) {
  const formats::ParsedBatch batch =
      formats::parse_batch(body, limits_.max_samples_per_batch, true, encoding);
  const Locked session = acquire(owner, id);
  return ingest_locked(*session.session, batch, jumps);
}

// The session as a batch's acknowledgement shows it; accepted, duplicate and new counts are 0.
IngestAck SessionService::session_ack(const Live& session, std::int64_t seq) const {
  const core::PipelineSummary summary = session.pipeline->summary();
  IngestAck ack;
  ack.seq = seq;
  ack.steps = summary.steps;
  ack.distance_m = summary.distance_m;
  ack.position_m = summary.position_m.head<2>();
  ack.late_samples = summary.late_samples;
  ack.missing_seqs = session.seqs.missing(kMaxMissingListed, &ack.missing_count);
  ack.warnings = session.units.warnings();
  return ack;
}

IngestAck SessionService::ingest_locked(Live& session, const formats::ParsedBatch& batch,
                                        TimeJumps jumps) {
  if (session.ended) throw conflict("session " + public_id(session.record.id) + " has ended");
  core::Pipeline& pipeline = *session.pipeline;
  // Merged across sensors before the pipeline's merger sees them, so that its hold applies between
  // batches and a batch of any length gives what its samples in 1 s batches give.
  const std::vector<core::Sample> samples = core::time_ordered(batch.samples);
  std::string payload = formats::pack_samples(samples);
  if (session.seqs.contains(batch.seq)) {
    require_same_batch(session, batch.seq, payload);
    // A retry of a batch already stored: acknowledged again, applied once.
    IngestAck ack = session_ack(session, batch.seq);
    ack.duplicate = true;
    return ack;
  }
  const std::int64_t max_jump_ns =
      jumps == TimeJumps::kRefuse ? limits_.max_time_jump_ns : INT64_MAX;
  check_no_jump_within(samples, max_jump_ns);
  SensorSpans spans;
  spans.add(samples);
  const bool in_order = session.seqs.empty() || batch.seq > session.seqs.max();
  // A batch that fills a gap is checked against its stored neighbours, and the session is replayed
  // with it before anything is stored.
  std::vector<storage::BatchRecord> with_fill;
  if (in_order) {
    check_follows(session.accepted, spans, max_jump_ns);
  } else {
    with_fill = batches_with_fill(session, batch.seq, spans, payload);
  }

  storage::BatchWrite write;
  write.session_id = session.record.id;
  write.batch = {batch.seq, static_cast<std::int64_t>(samples.size()), now_ms_(),
                 std::move(payload)};
  const std::uint64_t steps_before = pipeline.step_count();
  const std::uint64_t late_before = pipeline.late_samples();
  try {
    if (in_order) {
      pipeline.add(samples);
      refuse_if_late(session, late_before);
      session.units.add(samples);
      const std::uint64_t unstored = unstored_count(session);
      if (unstored >= kStepsWrittenTogether) {
        write.new_steps = unstored_steps(session);
      } else {
        write.steps_behind = static_cast<std::int64_t>(unstored);
      }
      write.new_track_points = pipeline.take_track_points();
      session.seqs.insert(batch.seq);
      write.summary_json = stored_result(session);
      if (!store_.append_batch(write)) throw unavailable("batch stored concurrently");
      session.record.summary_json = std::move(write.summary_json);
      session.stored_steps = pipeline.step_count() - static_cast<std::uint64_t>(write.steps_behind);
      session.accepted.add(spans);
    } else {
      // The steps behind go with the fill: should the recomputation's write fail, the store
      // answers the results from before it, complete.
      write.summary_json = session.record.summary_json;
      write.new_steps = unstored_steps(session);
      const std::vector<core::Step> kept_before = pipeline.steps();
      const std::uint64_t count_before = pipeline.step_count();
      const Recomputed recomputed = recompute_with_fill(session, with_fill, batch.seq);
      refuse_if_late(session, late_before);
      note_recomputed(session,
                      std::max(recomputed.unchanged_steps,
                               first_changed_step(kept_before, count_before, recomputed.steps)));
      if (!store_.append_batch(write)) throw unavailable("batch stored concurrently");
      session.record.summary_json = stored_result(session);
      store_.replace_results(session.record.id, session.record.settings_json, recomputed.steps,
                             recomputed.track, session.record.summary_json);
      session.stored_steps = session.pipeline->step_count();
    }
  } catch (...) {
    evict(session, session.record.id);  // the pipeline may be ahead of the store
    throw;
  }
  session.record.batch_count += 1;
  session.record.sample_count += static_cast<std::int64_t>(samples.size());
  session.record.max_seq = std::max(session.record.max_seq, batch.seq);
  if (in_order) note_in_order(session, batch.seq);
  trim_steps(session);
  session.changed.notify_all();

  core::Pipeline& now = *session.pipeline;
  IngestAck ack = session_ack(session, batch.seq);
  ack.accepted_samples = samples.size();
  ack.duplicate_timestamps = batch.duplicates;
  ack.new_steps = now.step_count() - std::min(steps_before, now.step_count());
  return ack;
}

void SessionService::require_same_batch(const Live& session, std::int64_t seq,
                                        const std::string& payload) {
  const std::optional<storage::BatchRecord> stored = store_.load_batch(session.record.id, seq);
  if (stored && stored->payload != payload &&
      formats::pack_samples(stored_samples(*stored)) != payload) {
    throw conflict("seq " + std::to_string(seq) +
                   " was already accepted with other samples; a retry must repeat its batch, "
                   "and new samples need a new seq");
  }
}

std::vector<storage::BatchRecord> SessionService::batches_with_fill(const Live& session,
                                                                    std::int64_t seq,
                                                                    const SensorSpans& spans,
                                                                    const std::string& payload) {
  std::vector<storage::BatchRecord> batches = store_.load_batches(session.record.id);
  const auto at = std::find_if(batches.begin(), batches.end(),
                               [&](const storage::BatchRecord& b) { return b.seq > seq; });
  // Each sensor's neighbours: the nearest batches before and after that have it (timestamps
  // increase in seq order, so those bound the fill), found walking outwards from the fill.
  const auto spans_until_found = [&](auto begin, auto end) {
    SensorSpans found;
    for (auto it = begin; it != end; ++it) {
      found.add(formats::unpack_samples(it->payload));
      bool all = true;
      for (std::size_t sensor = 0; sensor < core::kSensorCount; ++sensor) {
        all = all && (!spans.has[sensor] || found.has[sensor]);
      }
      if (all) break;
    }
    return found;
  };
  const SensorSpans before = spans_until_found(std::make_reverse_iterator(at), batches.rend());
  const SensorSpans after = spans_until_found(at, batches.end());
  check_fits_between(before, spans, after, seq);
  batches.insert(at, storage::BatchRecord{.seq = seq, .payload = payload});
  return batches;
}

void SessionService::note_in_order(Live& session, std::int64_t seq) {
  if (++session.batches_since_checkpoint < kCheckpointBatches) return;
  session.batches_since_checkpoint = 0;
  try {
    Checkpoint& checkpoint =
        session.checkpoints.emplace_back(Checkpoint{seq, *session.pipeline, session.units});
    // Its steps and track points are the session's (in memory or stored): the copy keeps neither.
    checkpoint.pipeline.forget_steps(0, 0);
    checkpoint.pipeline.take_track_points();
  } catch (const std::bad_alloc&) {
    return;  // the batch is committed: a later fill replays from an older checkpoint
  }
  if (session.checkpoints.size() > kCheckpointsKept) session.checkpoints.pop_front();
}

SessionService::Recomputed SessionService::recompute_with_fill(
    Live& session, const std::vector<storage::BatchRecord>& with_fill, std::int64_t seq) {
  while (!session.checkpoints.empty() && session.checkpoints.back().after_seq >= seq) {
    session.checkpoints.pop_back();
  }
  Recomputed recomputed;
  if (session.checkpoints.empty()) {
    ++fills_from_start_;
    replay(session, with_fill);
    recomputed.steps = session.pipeline->steps();
    recomputed.track = session.pipeline->take_track_points();
    return recomputed;
  }
  ++fills_from_checkpoint_;
  const Checkpoint& from = session.checkpoints.back();
  core::Pipeline pipeline = from.pipeline;
  formats::UnitWatch units = from.units;
  // The steps and track points before the checkpoint stay: the session keeps the latest steps,
  // the store has the older ones and the track.
  const std::uint64_t first_index = pipeline.step_count();
  recomputed.unchanged_steps = first_index;
  const std::vector<core::Step>& kept = session.pipeline->steps();
  const std::uint64_t kept_first =
      kept.empty() ? session.pipeline->step_count() : kept.front().index;
  if (std::min(kept_first, first_index) > 0) {
    recomputed.steps = store_.load_steps(session.record.id, 0, std::min(kept_first, first_index));
  }
  for (const core::Step& step : kept) {
    if (step.index >= first_index) break;
    if (step.index >= recomputed.steps.size()) recomputed.steps.push_back(step);
  }
  if (const std::optional<std::int64_t> until = pipeline.last_track_point_t_ns()) {
    for (const core::TrackPoint& point :
         store_.load_track(session.record.id, INT64_MIN, SIZE_MAX)) {
      if (point.t_ns > *until) break;
      recomputed.track.push_back(point);
    }
  }
  for (const storage::BatchRecord& batch : with_fill) {
    if (batch.seq <= from.after_seq) continue;
    const std::vector<core::Sample> samples = stored_samples(batch);
    pipeline.add(samples);
    units.add(samples);
    if (batch.seq == seq) session.accepted.add(samples);
  }
  const std::vector<core::Step>& replayed = pipeline.steps();
  recomputed.steps.insert(recomputed.steps.end(), replayed.begin(), replayed.end());
  const std::vector<core::TrackPoint> track = pipeline.take_track_points();
  recomputed.track.insert(recomputed.track.end(), track.begin(), track.end());
  session.pipeline = std::move(pipeline);
  session.units = std::move(units);
  session.points_text.clear();
  session.seqs.insert(seq);
  return recomputed;
}

void SessionService::refuse_if_late(const Live& session, std::uint64_t late_before) {
  const std::uint64_t late = session.pipeline->late_samples() - late_before;
  if (late == 0) return;
  throw unprocessable(
      std::to_string(late) +
          " of the batch's samples would be dropped: they are older than samples of another "
          "sensor already processed (more than the merger's hold apart, or placed before a "
          "later batch). Nothing was stored.",
      "");
}

SessionInfo SessionService::upload_recording(const std::string& owner, const std::string& id,
                                             std::vector<core::Sample> samples) {
  const Locked session = acquire(owner, id);
  Live& live = *session.session;
  if (!live.seqs.empty() || live.ended) {
    throw conflict("session " + id + " already has batches; upload into a new session");
  }
  samples = core::time_ordered(samples);
  if (samples.empty()) {
    finish_locked(live);
    return session_info(live.record);
  }
  // Stored in batches of upload_batch_samples, all in one transaction with the ended session's
  // results: after a crash or a store error the session has none of them, and a retry succeeds.
  std::vector<storage::BatchWrite> writes;
  try {
    for (std::size_t begin = 0; begin < samples.size(); begin += limits_.upload_batch_samples) {
      const std::size_t end = std::min(samples.size(), begin + limits_.upload_batch_samples);
      const std::span<const core::Sample> chunk(samples.data() + begin, end - begin);
      live.pipeline->add(chunk);
      live.units.add(chunk);
      live.accepted.add(chunk);
      const auto seq = static_cast<std::int64_t>(writes.size());
      live.seqs.insert(seq);
      storage::BatchWrite& write = writes.emplace_back();
      write.session_id = live.record.id;
      write.batch = {seq, static_cast<std::int64_t>(chunk.size()), now_ms_(),
                     formats::pack_samples({chunk.begin(), chunk.end()})};
    }
    live.ended = true;
    live.pipeline->finish();
    live.units.finish();
    writes.back().new_steps = live.pipeline->steps();
    writes.back().new_track_points = live.pipeline->take_track_points();
    writes.back().summary_json = stored_result(live);
    for (storage::BatchWrite& write : writes) write.summary_json = writes.back().summary_json;
    if (!store_.append_batches(writes)) throw unavailable("batch stored concurrently");
  } catch (...) {
    evict(live, live.record.id);  // the pipeline is ahead of the store
    throw;
  }
  live.record.summary_json = writes.back().summary_json;
  live.record.batch_count = static_cast<std::int64_t>(writes.size());
  live.record.sample_count = static_cast<std::int64_t>(samples.size());
  live.record.max_seq = static_cast<std::int64_t>(writes.size()) - 1;
  live.stored_steps = live.pipeline->step_count();
  trim_steps(live);
  live.changed.notify_all();
  return session_info(live.record);
}

void SessionService::finish_locked(Live& session) {
  if (session.ended) return;
  session.ended = true;
  session.pipeline->finish();
  session.units.finish();
  std::string summary = stored_result(session);
  try {
    store_.append_results(session.record.id, unstored_steps(session),
                          session.pipeline->take_track_points(), summary);
  } catch (...) {
    evict(session, session.record.id);
    throw;
  }
  session.record.summary_json = std::move(summary);
  session.stored_steps = session.pipeline->step_count();
  trim_steps(session);
  session.changed.notify_all();
}

std::uint64_t SessionService::unstored_count(const Live& session) {
  const std::uint64_t steps = session.pipeline->step_count();
  return steps - std::min(steps, session.stored_steps);
}

std::vector<core::Step> SessionService::unstored_steps(const Live& session) {
  const std::vector<core::Step>& kept = session.pipeline->steps();
  const auto unstored =
      static_cast<std::ptrdiff_t>(std::min<std::uint64_t>(kept.size(), unstored_count(session)));
  return {kept.end() - unstored, kept.end()};
}

void SessionService::write_steps_behind(Live& session) const {
  if (!session.loaded || session.evicted || unstored_count(session) == 0) return;
  store_.append_results(session.record.id, unstored_steps(session), {},
                        session.record.summary_json);
  session.stored_steps = session.pipeline->step_count();
}

void SessionService::trim_steps(Live& session) const {
  const std::size_t keep = std::max<std::size_t>(
      {1, limits_.resident_steps, static_cast<std::size_t>(unstored_count(session))});
  const std::size_t capacity = keep + std::max<std::size_t>(2, keep / 8);
  const std::vector<core::Step>& steps = session.pipeline->steps();
  // Trimmed halfway into the room, so that the next batch's steps fit in it; and given that room
  // once the steps are half the window, before the vector's own doubling would overshoot it.
  const bool full = steps.size() > keep + (capacity - keep) / 2;
  if (!full && (steps.size() <= keep / 2 || steps.capacity() == capacity)) return;
  try {
    if (session.pipeline->forget_steps(keep, capacity)) session.points_text.clear();
  } catch (const std::bad_alloc&) {
    // The batch is committed: keep every step this time, the next batch tries again.
  }
}

}  // namespace pedonav::service
