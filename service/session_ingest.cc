// SessionService: batches and uploaded recordings into a session's pipeline, in sequence order,
// each committed with its track points and summary before it is acknowledged; its steps go with
// the batch that leaves kStepsWrittenTogether without a row.
#include <algorithm>
#include <new>

#include "formats/batch_codec.h"
#include "service/service_error.h"
#include "service/session_internals.h"
#include "service/session_service.h"

namespace pedonav::service {
IngestAck SessionService::ingest_batch(const std::string& owner, const std::string& id,
                                       std::string_view body, formats::BatchEncoding encoding) {
  const formats::ParsedBatch batch =
      formats::parse_batch(body, limits_.max_samples_per_batch, true, encoding);
  const Locked session = acquire(owner, id);
  return ingest_locked(*session.session, batch);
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

IngestAck SessionService::ingest_locked(Live& session, const formats::ParsedBatch& batch) {
  if (session.ended) throw conflict("session " + public_id(session.record.id) + " has ended");
  core::Pipeline& pipeline = *session.pipeline;
  if (session.seqs.contains(batch.seq)) {
    // A retry of a batch already stored: acknowledged again, applied once.
    IngestAck ack = session_ack(session, batch.seq);
    ack.duplicate = true;
    return ack;
  }
  const bool in_order = session.seqs.empty() || batch.seq > session.seqs.max();
  if (in_order) {
    for (std::size_t sensor = 0; sensor < core::kSensorCount; ++sensor) {
      if (batch.counts[sensor] == 0 || !session.has_last[sensor]) continue;
      if (batch.first_t_ns[sensor] < session.last_t_ns[sensor]) {
        const std::string name(core::sensor_name(static_cast<core::Sensor>(sensor)));
        throw unprocessable("timestamp " + std::to_string(batch.first_t_ns[sensor]) +
                                " is earlier than the last accepted " + name + " sample (" +
                                std::to_string(session.last_t_ns[sensor]) + ")",
                            "/" + name + "/0/0");
      }
    }
  }

  storage::BatchWrite write;
  write.session_id = session.record.id;
  write.batch = {batch.seq, static_cast<std::int64_t>(batch.samples.size()), now_ms_(),
                 formats::pack_samples(batch.samples)};
  const std::uint64_t steps_before = pipeline.step_count();
  try {
    if (in_order) {
      pipeline.add(batch.samples);
      session.units.add(batch.samples);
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
    } else {
      // A batch that fills a gap: store it, then recompute the session in sequence order. The
      // steps behind go with it: should the recomputation fail, the store answers the results
      // from before it, complete.
      write.summary_json = session.record.summary_json;
      write.new_steps = unstored_steps(session);
      if (!store_.append_batch(write)) throw unavailable("batch stored concurrently");
      rebuild(session);
      session.record.summary_json = stored_result(session);
      store_.replace_results(session.record.id, session.record.settings_json, pipeline.steps(),
                             pipeline.take_track_points(), session.record.summary_json);
      session.stored_steps = pipeline.step_count();
    }
  } catch (...) {
    evict(session, session.record.id);  // the pipeline may be ahead of the store
    throw;
  }
  for (std::size_t i = 0; i < batch.samples.size(); ++i) {
    const core::Sample& sample = batch.samples[i];
    const auto sensor = static_cast<std::size_t>(sample.sensor);
    session.last_t_ns[sensor] =
        session.has_last[sensor] ? std::max(session.last_t_ns[sensor], sample.t_ns) : sample.t_ns;
    session.has_last[sensor] = true;
  }
  session.record.batch_count += 1;
  session.record.sample_count += static_cast<std::int64_t>(batch.samples.size());
  session.record.max_seq = std::max(session.record.max_seq, batch.seq);
  trim_steps(session);
  session.changed.notify_all();

  IngestAck ack = session_ack(session, batch.seq);
  ack.accepted_samples = batch.samples.size();
  ack.duplicate_timestamps = batch.duplicates;
  ack.new_steps = pipeline.step_count() - std::min(steps_before, pipeline.step_count());
  return ack;
}

SessionInfo SessionService::upload_recording(const std::string& owner, const std::string& id,
                                             std::vector<core::Sample> samples) {
  const Locked session = acquire(owner, id);
  if (!session->seqs.empty()) {
    throw conflict("session " + id + " already has batches; upload into a new session");
  }
  std::stable_sort(samples.begin(), samples.end(),
                   [](const core::Sample& a, const core::Sample& b) { return a.t_ns < b.t_ns; });
  formats::ParsedBatch batch;
  for (std::size_t begin = 0; begin < samples.size(); begin += limits_.upload_batch_samples) {
    const std::size_t end = std::min(samples.size(), begin + limits_.upload_batch_samples);
    batch.samples.assign(samples.begin() + static_cast<std::ptrdiff_t>(begin),
                         samples.begin() + static_cast<std::ptrdiff_t>(end));
    batch.counts = {};
    ingest_locked(*session.session, batch);
    ++batch.seq;
  }
  finish_locked(*session.session);
  return session_info(session->record);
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
