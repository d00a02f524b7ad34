// SessionService: a session's lifecycle (create, load and rebuild, read, reprocess, end, delete)
// and the waits of its live stream. Ingest, the signal replay and device profiles are in
// session_ingest.cc, session_signal.cc and device_profiles.cc.
#include "service/session_service.h"

#include <algorithm>
#include <optional>
#include <random>
#include <regex>

#include "core/calibration_estimation.h"
#include "core/ins.h"
#include "formats/calibration_json.h"
#include "formats/field_error.h"
#include "formats/json_depth.h"
#include "service/service_error.h"
#include "service/session_internals.h"
#include "service/session_result_json.h"

namespace pedonav::service {
namespace {

std::string new_session_id() {
  static std::mutex mutex;
  static std::mt19937_64 rng{std::random_device{}()};
  const std::lock_guard lock(mutex);
  static constexpr char kDigits[] = "0123456789abcdef";
  std::string id(16, '0');
  std::uint64_t bits = rng();
  for (char& c : id) {
    c = kDigits[bits & 15u];
    bits >>= 4;
  }
  return id;
}

bool is_valid_id(const std::string& id) {
  static const std::regex kId(kSessionIdPattern);
  return std::regex_match(id, kId);
}

// A device id from the body: empty (no device), or one that GET /v1/devices/{id} can reach.
std::string device_id_field(const nlohmann::json& body) {
  static const std::regex kDeviceId(kDeviceIdPattern);
  if (!body.contains("device_id")) return "";
  const nlohmann::json& value = body["device_id"];
  if (!value.is_string() || !std::regex_match(value.get<std::string>(), kDeviceId)) {
    throw formats::FieldError("/device_id",
                              "expected 1–128 letters, digits, '-', '_', '.' or ':' (it is part of "
                              "the device's URL, /v1/devices/{id})");
  }
  return value.get<std::string>();
}

std::string string_field(const nlohmann::json& body, const char* key, std::size_t max_length) {
  if (!body.contains(key)) return "";
  const nlohmann::json& value = body[key];
  if (!value.is_string() || value.get<std::string>().size() > max_length) {
    throw formats::FieldError(
        std::string("/") + key,
        "expected a string of at most " + std::to_string(max_length) + " characters");
  }
  return value.get<std::string>();
}

// A PUT of an existing id with another body would be ignored silently: it is refused instead.
void require_same_session(const storage::SessionRecord& stored, const storage::SessionRecord& asked,
                          const SessionSettings& requested) {
  const SessionSettings stored_requested =
      resolved_from_json(nlohmann::json::parse(stored.settings_json)).requested;
  if (stored.device_id != asked.device_id || stored.name != asked.name ||
      settings_to_json(stored_requested) != settings_to_json(requested)) {
    throw conflict("session " + public_id(stored.id) +
                   " exists with another device_id, name or settings: PUT the same body to get "
                   "it, or PATCH its settings");
  }
}

// Where step `index` is among the steps a pipeline keeps, whose indices run on without a gap:
// past the last when it has not been taken yet, nullopt when forgotten (the store has it).
std::optional<std::size_t> kept_position(const std::vector<core::Step>& kept, std::uint64_t index) {
  const std::uint64_t first = kept.empty() ? index : kept.front().index;
  if (index < first) return std::nullopt;
  return static_cast<std::size_t>(std::min<std::uint64_t>(index - first, kept.size()));
}

}  // namespace

SessionInfo session_info(const storage::SessionRecord& record) {
  SessionInfo info;
  info.id = public_id(record.id);
  info.device_id = record.device_id;
  info.name = record.name;
  info.created_at_ms = record.created_at_ms;
  const nlohmann::json settings = nlohmann::json::parse(record.settings_json);
  info.settings = resolved_from_json(settings);
  if (settings.contains("step_length_model")) {
    info.results_step_length_model = info.settings.pipeline().step_length_model;
  }
  info.batches = record.batch_count;
  info.samples = record.sample_count;
  info.max_seq = record.max_seq;
  info.result = result_from_json(nlohmann::json::parse(record.summary_json));
  return info;
}

SessionService::SessionService(storage::Store& store, ServiceLimits limits,
                               std::function<std::int64_t()> now_ms,
                               std::function<std::int64_t()> idle_clock_ms)
    : store_(store),
      limits_(limits),
      now_ms_(std::move(now_ms)),
      idle_clock_ms_(std::move(idle_clock_ms)),
      // Above every generation an earlier process handed out (at fewer than 1,000 a millisecond).
      generations_(static_cast<std::uint64_t>(std::max<std::int64_t>(0, now_ms_())) * 1000) {}

std::int64_t SessionService::steady_clock_ms() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

SessionService::Created SessionService::create_session(const std::string& owner,
                                                       const nlohmann::json& body,
                                                       std::optional<std::string> id) {
  if (!body.is_object()) throw formats::FieldError("", "expected an object");
  for (const auto& [key, value] : body.items()) {
    if (key != "device_id" && key != "name" && key != "settings") {
      throw formats::FieldError("/" + key, "unknown field; expected device_id, name, settings");
    }
  }
  if (id && !is_valid_id(*id)) {
    throw bad_request("a session id is 1–64 letters, digits, '-' or '_'");
  }
  storage::SessionRecord record;
  const std::string public_session_id = id.value_or(new_session_id());
  record.id = storage_key(owner, public_session_id);
  record.owner = owner;
  record.device_id = device_id_field(body);
  record.name = string_field(body, "name", 256);
  record.created_at_ms = now_ms_();
  const SessionSettings requested = body.contains("settings")
                                        ? settings_from_json(body["settings"], "/settings")
                                        : SessionSettings{};
  // PUT is idempotent: the same id and body again return the session as it is.
  if (id) {
    if (const std::optional<storage::SessionRecord> stored =
            store_.find_session(owner, record.id)) {
      require_same_session(*stored, record, requested);
      return {false, get_session(owner, *id)};
    }
  }
  const std::optional<storage::DeviceRecord> profile = device(owner, record.device_id);
  std::optional<double> device_step = profile ? profile->step_length_m : std::nullopt;
  std::optional<core::Calibration> device_calibration;
  if (profile && !profile->calibration_json.empty()) {
    device_calibration =
        formats::calibration_from_json(nlohmann::json::parse(profile->calibration_json));
  }
  const ResolvedSettings resolved = resolve_settings(requested, device_step, device_calibration);
  record.settings_json = resolved_to_json(resolved).dump();

  if (static_cast<std::size_t>(store_.count_sessions(owner)) >= limits_.max_sessions_per_owner) {
    throw too_large("at most " + std::to_string(limits_.max_sessions_per_owner) +
                    " sessions per API key; delete old ones first");
  }
  Live fresh;
  fresh.record = record;
  fresh.settings = resolved;
  fresh.pipeline.emplace(resolved.pipeline());
  record.summary_json = stored_result(fresh);
  if (!store_.create_session(record)) {
    // Same id created meanwhile by this owner (a raced PUT, or a random id drawn twice).
    if (id) {
      if (const std::optional<storage::SessionRecord> stored =
              store_.find_session(owner, record.id)) {
        require_same_session(*stored, record, requested);
      }
      return {false, get_session(owner, *id)};
    }
    throw conflict("session id " + public_session_id + " is taken");
  }
  return {true, get_session(owner, public_session_id)};
}

SessionService::Locked SessionService::acquire(const std::string& owner, const std::string& id) {
  const std::string key = storage_key(owner, id);
  constexpr int kAttempts = 3;
  for (int attempt = 0; attempt < kAttempts; ++attempt) {
    std::shared_ptr<Live> session;
    {
      Unloaded unloaded;  // destroyed after the lock is released
      const std::lock_guard lock(sessions_mutex_);
      std::shared_ptr<Live>& slot = sessions_[key];
      if (!slot) slot = std::make_shared<Live>();
      session = slot;
      unloaded = note_use_locked(session.get());
    }
    std::unique_lock lock(session->mutex);
    if (session->evicted) continue;
    if (!session->loaded) {
      try {
        load(*session, owner, key);
      } catch (...) {
        evict(*session, key);
        throw;
      }
    }
    if (session->record.owner != owner) throw not_found("no session " + id);
    return {std::move(session), std::move(lock)};
  }
  throw unavailable("session " + id + " could not be loaded");
}

SessionService::Unloaded SessionService::note_use_locked(Live* used) {
  constexpr std::int64_t kSweepIntervalMs = 1000;
  const std::int64_t now_ms = idle_clock_ms_();
  if (used != nullptr) used->last_used_ms = now_ms;
  Unloaded unloaded;
  unloaded.service_ = this;
  if (now_ms - last_unload_ms_ < kSweepIntervalMs) return unloaded;
  last_unload_ms_ = now_ms;
  // Copies of a Live are taken only under sessions_mutex_, so one held by the map alone is in no
  // request, no ingest and no wait, and none can start meanwhile. The store has all of it once its
  // steps behind are written: until then it stays, and no second copy of it can be loaded.
  for (auto it = sessions_.begin(); it != sessions_.end();) {
    if (it->second.use_count() == 1 &&
        now_ms - it->second->last_used_ms.load() >= limits_.unload_idle_ms) {
      // use_count is a relaxed read: pair it with the release of the last request's copy.
      std::atomic_thread_fence(std::memory_order_acquire);
      if (it->second->loaded && unstored_count(*it->second) > 0) {
        unloaded.to_store_.push_back(it->second);
        ++it;
        continue;
      }
      unloaded.freed_.push_back(std::move(it->second));
      it = sessions_.erase(it);
    } else {
      ++it;
    }
  }
  return unloaded;
}

SessionService::Unloaded::~Unloaded() {
  for (const std::shared_ptr<Live>& live : to_store_) {
    try {
      const std::lock_guard lock(live->mutex);
      service_->write_steps_behind(*live);
    } catch (...) {
      // Left for the next sweep; the session stays in memory meanwhile.
    }
  }
}

std::size_t SessionService::resident_sessions() {
  Unloaded unloaded;
  const std::lock_guard lock(sessions_mutex_);
  unloaded = note_use_locked(nullptr);
  return sessions_.size();
}

void SessionService::load(Live& session, const std::string& owner, const std::string& key) {
  std::optional<storage::SessionRecord> record = store_.find_session(owner, key);
  if (!record) throw not_found("no session " + public_id(key));
  session.record = *record;
  session.settings = resolved_from_json(nlohmann::json::parse(record->settings_json));
  session.ended = is_ended(record->summary_json);
  rebuild(session);
  // The pipeline is deterministic, so the replay reproduces the stored results bit for bit —
  // unless this build's algorithm differs from the one that stored them (an upgrade): then the
  // session's results are recomputed, so that old and new steps never mix.
  const std::string summary = stored_result(session);
  const std::uint64_t steps = session.pipeline->step_count();
  if (summary == record->summary_json) {
    session.pipeline->take_track_points();  // already stored
    // The steps still without a row when the server stopped (or crashed) are the replay's last.
    session.stored_steps =
        steps - std::min(steps, static_cast<std::uint64_t>(
                                    std::max<std::int64_t>(0, record->steps_behind)));
    if (session.stored_steps < steps) {
      store_.append_results(key, unstored_steps(session), {}, summary);
      session.stored_steps = steps;
    }
  } else {
    session.record.settings_json = resolved_to_json(session.settings).dump();
    session.record.summary_json = summary;
    store_.replace_results(key, session.record.settings_json, session.pipeline->steps(),
                           session.pipeline->take_track_points(), summary);
    session.stored_steps = steps;
  }
  trim_steps(session);
  session.generation = ++generations_;
  session.recomputed.clear();
  session.known_from_generation = session.generation;
  session.loaded = true;
}

// Replays every stored batch in sequence order into a fresh pipeline.
void SessionService::rebuild(Live& session) {
  replay(session, store_.load_batches(session.record.id));
}

void SessionService::replay(Live& session, const std::vector<storage::BatchRecord>& batches) {
  session.pipeline.emplace(session.settings.pipeline());
  session.points_text.clear();
  session.seqs.clear();
  session.accepted = {};
  session.units = {};
  session.checkpoints.clear();
  session.batches_since_checkpoint = 0;
  // Checkpoints as in ingest, over the last batches only (copying the pipeline costs its steps).
  const std::size_t checkpoints_from =
      batches.size() -
      std::min(batches.size(), kCheckpointsKept * static_cast<std::size_t>(kCheckpointBatches));
  for (std::size_t i = 0; i < batches.size(); ++i) {
    const storage::BatchRecord& batch = batches[i];
    const std::vector<core::Sample> samples = stored_samples(batch);
    session.pipeline->add(samples);
    session.units.add(samples);
    session.seqs.insert(batch.seq);
    session.accepted.add(samples);
    if (i >= checkpoints_from && !session.ended) note_in_order(session, batch.seq);
  }
  if (session.ended) {
    session.pipeline->finish();
    session.units.finish();
  }
}

void SessionService::note_recomputed(Live& session, std::uint64_t first_index) {
  constexpr std::size_t kRecomputationsKept = 16;
  session.generation = ++generations_;
  session.recomputed.emplace_back(session.generation, first_index);
  if (session.recomputed.size() > kRecomputationsKept) {
    session.known_from_generation = session.recomputed.front().first;
    session.recomputed.pop_front();
  }
}

void SessionService::evict(Live& session, const std::string& id) {
  session.evicted = true;
  session.changed.notify_all();
  const std::lock_guard lock(sessions_mutex_);
  const auto it = sessions_.find(id);
  if (it != sessions_.end() && it->second.get() == &session) sessions_.erase(it);
}

SessionResult SessionService::result(const Live& session) const {
  SessionResult result;
  result.engine = session.pipeline->summary();
  result.ended = session.ended;
  result.missing_seqs = session.seqs.missing(kMaxMissingListed, &result.missing_count);
  result.warnings = session.units.warnings();
  return result;
}

std::string SessionService::stored_result(const Live& session) const {
  return result_json_text(result(session));
}

SessionInfo SessionService::get_session(const std::string& owner, const std::string& id) {
  const std::optional<storage::SessionRecord> record =
      store_.find_session(owner, storage_key(owner, id));
  if (!record) throw not_found("no session " + id);
  return session_info(*record);
}

SessionPage SessionService::list_sessions(const std::string& owner, std::size_t limit,
                                          std::optional<std::string> cursor) {
  if (cursor) {
    if (!store_.find_session(owner, storage_key(owner, *cursor))) {
      throw bad_request("query parameter cursor: no session " + *cursor +
                        "; pass the next_cursor of the previous page");
    }
    cursor = storage_key(owner, *cursor);
  }
  const std::vector<storage::SessionRecord> records =
      store_.list_sessions(owner, limit + 1, std::move(cursor));
  SessionPage page;
  for (std::size_t i = 0; i < records.size() && i < limit; ++i) {
    page.sessions.push_back(session_info(records[i]));
  }
  if (records.size() > limit) page.next_cursor = public_id(records[limit - 1].id);
  return page;
}

void SessionService::delete_session(const std::string& owner, const std::string& id) {
  // Under the session's lock, so that no batch for it is half-way through.
  const Locked session = acquire(owner, id);
  if (!store_.delete_session(owner, session->record.id)) throw not_found("no session " + id);
  session->ended = true;
  evict(*session.session, session->record.id);
}

SessionInfo SessionService::end_session(const std::string& owner, const std::string& id) {
  const Locked session = acquire(owner, id);
  finish_locked(*session.session);
  return session_info(session->record);
}

SessionInfo SessionService::reprocess(const std::string& owner, const std::string& id,
                                      const nlohmann::json& body) {
  if (!body.is_object() || !body.contains("settings") || !body["settings"].is_object()) {
    throw formats::FieldError("/settings", "expected {\"settings\": {...}}");
  }
  const bool refresh_profile = refreshes_device_profile(body);
  const Locked session = acquire(owner, id);
  // JSON Merge Patch (RFC 7396) onto the settings the session was given: fields not named keep
  // their values, a field set to null returns to its default. merge_patch recurses once per level
  // of the patch: bounded first (50,000 levels overflowed the thread's stack).
  formats::check_json_depth(body["settings"], "/settings", formats::kMaxJsonDepth - 1);
  nlohmann::json merged = settings_to_json(session->settings.requested);
  merged.merge_patch(body["settings"]);
  const SessionSettings requested = settings_from_json(merged, "/settings");
  // The device profile the session was resolved with, unless the PATCH asks for today's.
  std::optional<double> device_step = session->settings.device_step_length_m;
  std::optional<core::Calibration> device_calibration = session->settings.device_calibration;
  if (refresh_profile) {
    const std::optional<storage::DeviceRecord> profile = device(owner, session->record.device_id);
    device_step = profile ? profile->step_length_m : std::nullopt;
    device_calibration.reset();
    if (profile && !profile->calibration_json.empty()) {
      device_calibration =
          formats::calibration_from_json(nlohmann::json::parse(profile->calibration_json));
    }
  }
  session->settings = resolve_settings(requested, device_step, device_calibration);
  session->record.settings_json = resolved_to_json(session->settings).dump();
  std::string summary;
  try {
    rebuild(*session.session);
    note_recomputed(*session.session, 0);
    summary = stored_result(*session.session);
    store_.replace_results(session->record.id, session->record.settings_json,
                           session->pipeline->steps(), session->pipeline->take_track_points(),
                           summary);
    session->stored_steps = session->pipeline->step_count();
    trim_steps(*session.session);
  } catch (...) {
    evict(*session.session, session->record.id);
    throw;
  }
  session->record.summary_json = std::move(summary);
  session->changed.notify_all();
  return session_info(session->record);
}

bool SessionService::read_resident_page(const std::string& owner, const std::string& key,
                                        std::uint64_t since_index, std::size_t limit,
                                        const ResidentPageReader& read) {
  std::shared_ptr<Live> live;
  {
    Unloaded unloaded;
    const std::lock_guard lock(sessions_mutex_);
    if (const auto found = sessions_.find(key); found != sessions_.end()) live = found->second;
    unloaded = note_use_locked(live.get());  // a session being read stays: pages from memory
  }
  if (!live) return false;
  const std::lock_guard lock(live->mutex);
  if (!live->loaded || live->evicted || live->record.owner != owner) return false;
  const std::vector<core::Step>& all = live->pipeline->steps();
  const std::optional<std::size_t> first = kept_position(all, since_index);
  if (!first) return false;  // forgotten: the store answers
  read(*live, *first, std::min(limit, all.size() - *first));
  return true;
}

// A session in memory answers from its pipeline: no query, no rows to decode. Others, and steps a
// pipeline has forgotten, are read from the store, which has every step but a session's latest
// few (kStepsWrittenTogether): those are in memory, or written by the session's load.
std::vector<core::Step> SessionService::steps(const std::string& owner, const std::string& id,
                                              std::uint64_t since_index, std::size_t limit) {
  const std::string key = storage_key(owner, id);
  std::vector<core::Step> page;
  const auto append = [&page](Live& live, std::size_t first, std::size_t count) {
    const auto begin = live.pipeline->steps().begin() + static_cast<std::ptrdiff_t>(first);
    page.insert(page.end(), begin, begin + static_cast<std::ptrdiff_t>(count));
  };
  if (read_resident_page(owner, key, since_index, limit, append)) return page;
  const std::optional<storage::SessionRecord> record = store_.find_session(owner, key);
  if (!record) throw not_found("no session " + id);
  // Steps behind in a session not in memory (a kill): loading it writes them. One in memory only
  // waits here for its lock; its latest steps come from memory below.
  if (record->steps_behind > 0) acquire(owner, id);
  page = store_.load_steps(key, since_index, limit);
  // The store's steps end where the latest, in memory only, begin; a trim between the two reads
  // can move that point once more.
  constexpr int kRounds = 3;
  for (int round = 0; round < kRounds && page.size() < limit; ++round) {
    const std::uint64_t next = page.empty() ? since_index : page.back().index + 1;
    if (read_resident_page(owner, key, next, limit - page.size(), append)) break;
    const std::vector<core::Step> stored = store_.load_steps(key, next, limit - page.size());
    if (stored.empty()) break;
    page.insert(page.end(), stored.begin(), stored.end());
  }
  return page;
}

std::string SessionService::trajectory_json(const std::string& owner, const std::string& id,
                                            std::uint64_t since_index, std::size_t limit) {
  std::string json;
  const auto write = [&](Live& live, std::size_t first, std::size_t count) {
    const std::vector<core::Step>& all = live.pipeline->steps();
    live.points_text.extend(all);
    const std::uint64_t next = count == 0 ? since_index : all[first + count - 1].index + 1;
    json = formats::trajectory_page_json(id, since_index, next, all.size() - first > limit,
                                         live.points_text.range(first, count));
  };
  if (read_resident_page(owner, storage_key(owner, id), since_index, limit, write)) return json;
  std::vector<core::Step> page = steps(owner, id, since_index, limit + 1);
  const bool more = page.size() > limit;  // one beyond the page: there is a next one
  page.resize(std::min(page.size(), limit));
  const std::uint64_t next = page.empty() ? since_index : page.back().index + 1;
  return formats::trajectory_page_json(id, since_index, next, more, page);
}

std::vector<core::TrackPoint> SessionService::track(const std::string& owner, const std::string& id,
                                                    std::int64_t since_t_ns, std::size_t limit) {
  const std::string key = storage_key(owner, id);
  if (!store_.find_session(owner, key)) throw not_found("no session " + id);
  return store_.load_track(key, since_t_ns, limit);
}

std::optional<Anchor> SessionService::anchor(const std::string& owner, const std::string& id) {
  const std::optional<storage::SessionRecord> record =
      store_.find_session(owner, storage_key(owner, id));
  if (!record) throw not_found("no session " + id);
  return resolved_from_json(nlohmann::json::parse(record->settings_json)).requested.anchor;
}

StepUpdate SessionService::wait_for_steps(const std::string& owner, const std::string& id,
                                          std::uint64_t since_index,
                                          std::chrono::milliseconds timeout,
                                          std::optional<std::uint64_t> known_generation) {
  Locked session = acquire(owner, id);
  Live& live = *session.session;
  const auto stale = [&] { return known_generation && *known_generation != live.generation; };
  live.changed.wait_for(session.lock, timeout, [&] {
    return shutting_down_ || live.ended || live.evicted ||
           live.pipeline->step_count() > since_index || stale();
  });
  if (stale()) {
    // The earliest change since the known generation, when this copy of the session knows it;
    // else (an older copy's, or a generation from before the latest kept) all of them.
    std::uint64_t first_changed = 0;
    if (*known_generation >= live.known_from_generation && *known_generation < live.generation) {
      first_changed = UINT64_MAX;
      for (const auto& [generation, first_index] : live.recomputed) {
        if (generation > *known_generation) first_changed = std::min(first_changed, first_index);
      }
    }
    if (first_changed < since_index) {
      StepUpdate reset;
      reset.reset_from_index = first_changed;
      reset.generation = live.generation;
      return reset;
    }
  }
  StepUpdate update;
  update.generation = live.generation;
  update.ended = live.ended || shutting_down_;
  if (live.evicted || live.pipeline->step_count() <= since_index) return update;
  const std::vector<core::Step>& kept = live.pipeline->steps();
  if (const std::optional<std::size_t> first = kept_position(kept, since_index)) {
    update.steps.assign(kept.begin() + static_cast<std::ptrdiff_t>(*first), kept.end());
  } else {
    // Forgotten by the pipeline, so in the store. A page at a time, so that a stream joining a
    // long session at step 0 holds the session's lock for no long query; it asks again.
    constexpr std::size_t kStorePageSteps = 1000;
    update.steps = store_.load_steps(live.record.id, since_index, kStorePageSteps);
    // Short of a page: the store's steps ended, and the latest, without a row yet, follow.
    const std::uint64_t next = update.steps.empty() ? since_index : update.steps.back().index + 1;
    if (const std::optional<std::size_t> latest = kept_position(kept, next);
        latest && update.steps.size() < kStorePageSteps) {
      update.steps.insert(update.steps.end(), kept.begin() + static_cast<std::ptrdiff_t>(*latest),
                          kept.end());
    }
  }
  return update;
}

void SessionService::shutdown() {
  std::vector<std::shared_ptr<Live>> sessions;
  {
    const std::lock_guard lock(sessions_mutex_);
    shutting_down_ = true;
    for (const auto& [id, session] : sessions_) sessions.push_back(session);
  }
  for (const std::shared_ptr<Live>& session : sessions) {
    const std::lock_guard lock(session->mutex);
    session->changed.notify_all();
    try {
      write_steps_behind(*session);
    } catch (...) {
      // The session's next load writes them.
    }
  }
}

bool SessionService::is_shutting_down() const { return shutting_down_; }

}  // namespace pedonav::service
