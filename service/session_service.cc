#include "service/session_service.h"

#include <algorithm>
#include <random>
#include <regex>

#include "core/calibration_estimation.h"
#include "core/ins.h"
#include "formats/calibration_json.h"
#include "formats/field_error.h"
#include "formats/summary_json.h"
#include "service/service_error.h"

namespace pedonav::service {
namespace {

constexpr std::size_t kMaxMissingListed = 100;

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
  static const std::regex kId("[A-Za-z0-9_-]{1,64}");
  return std::regex_match(id, kId);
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

// Sequence numbers below the highest received that never arrived: counted gap by gap between the
// stored ones (a gap of 2^52 costs no more than a gap of one), the first hundred listed.
std::vector<std::int64_t> missing_seqs(const std::set<std::int64_t>& seqs, std::int64_t* count) {
  std::vector<std::int64_t> missing;
  *count = 0;
  std::int64_t expected = 0;
  for (const std::int64_t seq : seqs) {
    *count += seq - expected;
    for (std::int64_t gap = expected; gap < seq && missing.size() < kMaxMissingListed; ++gap) {
      missing.push_back(gap);
    }
    expected = seq + 1;
  }
  return missing;
}

// Session ids are the client's and scoped to their owner: the store, whose ids are unique across
// owners, keeps owner "alice"'s session "s1" as "alice~s1" ('~' is never in a session id), so two
// API keys can use the same id and neither can learn which ids the other holds.
std::string storage_key(const std::string& owner, const std::string& id) {
  return owner.empty() ? id : owner + "~" + id;
}

std::string public_id(const std::string& key) { return key.substr(key.rfind('~') + 1); }

}  // namespace

SessionService::SessionService(storage::Store& store, ServiceLimits limits,
                               std::function<std::int64_t()> now_ms)
    : store_(store), limits_(limits), now_ms_(std::move(now_ms)) {}

std::optional<storage::DeviceRecord> SessionService::device(const std::string& owner,
                                                            const std::string& device_id) {
  if (device_id.empty()) return std::nullopt;
  return store_.find_device(owner, device_id);
}

std::pair<int, nlohmann::json> SessionService::create_session(const std::string& owner,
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
  if (id) {
    // PUT is idempotent: the same id again returns the session as it is.
    if (store_.find_session(owner, storage_key(owner, *id))) return {200, get_session(owner, *id)};
  }
  storage::SessionRecord record;
  const std::string public_session_id = id.value_or(new_session_id());
  record.id = storage_key(owner, public_session_id);
  record.owner = owner;
  record.device_id = string_field(body, "device_id", 128);
  record.name = string_field(body, "name", 256);
  record.created_at_ms = now_ms_();
  const SessionSettings requested = body.contains("settings")
                                        ? settings_from_json(body["settings"], "/settings")
                                        : SessionSettings{};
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
  record.summary_json = summary_json(fresh).dump();
  if (!store_.create_session(record)) {
    // Same id created meanwhile by this owner (a raced PUT, or a random id drawn twice).
    if (id) return {200, get_session(owner, *id)};
    throw conflict("session id " + public_session_id + " is taken");
  }
  return {201, get_session(owner, public_session_id)};
}

SessionService::Locked SessionService::acquire(const std::string& owner, const std::string& id) {
  const std::string key = storage_key(owner, id);
  constexpr int kAttempts = 3;
  for (int attempt = 0; attempt < kAttempts; ++attempt) {
    std::shared_ptr<Live> session;
    {
      const std::lock_guard lock(sessions_mutex_);
      std::shared_ptr<Live>& slot = sessions_[key];
      if (!slot) slot = std::make_shared<Live>();
      session = slot;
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

void SessionService::load(Live& session, const std::string& owner, const std::string& key) {
  std::optional<storage::SessionRecord> record = store_.find_session(owner, key);
  if (!record) throw not_found("no session " + public_id(key));
  session.record = *record;
  session.settings = resolved_from_json(nlohmann::json::parse(record->settings_json));
  session.ended = nlohmann::json::parse(record->summary_json).value("status", "") == "ended";
  rebuild(session);
  // The pipeline is deterministic, so the replay reproduces the stored results bit for bit —
  // unless this build's algorithm differs from the one that stored them (an upgrade): then the
  // session's results are recomputed, so that old and new steps never mix.
  const std::string summary = summary_json(session).dump();
  if (summary == record->summary_json) {
    session.pipeline->take_track_points();  // already stored
  } else {
    session.record.settings_json = resolved_to_json(session.settings).dump();
    session.record.summary_json = summary;
    store_.replace_results(key, session.record.settings_json, session.pipeline->steps(),
                           session.pipeline->take_track_points(), summary);
  }
  session.loaded = true;
}

// Replays every stored batch in sequence order into a fresh pipeline.
void SessionService::rebuild(Live& session) {
  session.pipeline.emplace(session.settings.pipeline());
  session.seqs.clear();
  session.has_last = {};
  for (const storage::BatchRecord& batch : store_.load_batches(session.record.id)) {
    const std::vector<core::Sample> samples = formats::unpack_samples(batch.payload);
    session.pipeline->add(samples);
    session.seqs.insert(batch.seq);
    for (const core::Sample& sample : samples) {
      const auto sensor = static_cast<std::size_t>(sample.sensor);
      session.last_t_ns[sensor] =
          session.has_last[sensor] ? std::max(session.last_t_ns[sensor], sample.t_ns) : sample.t_ns;
      session.has_last[sensor] = true;
    }
  }
  if (session.ended) session.pipeline->finish();
}

void SessionService::evict(Live& session, const std::string& id) {
  session.evicted = true;
  session.changed.notify_all();
  const std::lock_guard lock(sessions_mutex_);
  const auto it = sessions_.find(id);
  if (it != sessions_.end() && it->second.get() == &session) sessions_.erase(it);
}

nlohmann::json SessionService::summary_json(const Live& session) const {
  nlohmann::json summary = formats::summary_to_json(session.pipeline->summary());
  std::int64_t missing_count = 0;
  summary["status"] = session.ended ? "ended" : "active";
  summary["missing_seqs"] = missing_seqs(session.seqs, &missing_count);
  summary["missing_count"] = missing_count;
  return summary;
}

nlohmann::json SessionService::session_json(const Live& session) const {
  const storage::SessionRecord& record = session.record;
  const nlohmann::json summary = nlohmann::json::parse(record.summary_json);
  return {{"id", public_id(record.id)},
          {"device_id", record.device_id},
          {"name", record.name},
          {"created_at_ms", record.created_at_ms},
          {"status", summary.value("status", "active")},
          {"settings", nlohmann::json::parse(record.settings_json)},
          {"batches", record.batch_count},
          {"samples", record.sample_count},
          {"max_seq", record.max_seq},
          {"missing_seqs", summary.value("missing_seqs", nlohmann::json::array())},
          {"missing_count", summary.value("missing_count", std::int64_t{0})},
          {"last_sample_t_ns", summary.value("last_t_ns", std::int64_t{0})},
          {"summary", summary}};
}

nlohmann::json SessionService::get_session(const std::string& owner, const std::string& id) {
  const std::optional<storage::SessionRecord> record =
      store_.find_session(owner, storage_key(owner, id));
  if (!record) throw not_found("no session " + id);
  Live view;
  view.record = *record;
  return session_json(view);
}

nlohmann::json SessionService::list_sessions(const std::string& owner, std::size_t limit,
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
  nlohmann::json items = nlohmann::json::array();
  for (std::size_t i = 0; i < records.size() && i < limit; ++i) {
    Live view;
    view.record = records[i];
    nlohmann::json session = session_json(view);
    session.erase("settings");
    items.push_back(std::move(session));
  }
  nlohmann::json page = {{"sessions", items}};
  page["next_cursor"] =
      records.size() > limit ? nlohmann::json(public_id(records[limit - 1].id)) : nullptr;
  return page;
}

void SessionService::delete_session(const std::string& owner, const std::string& id) {
  // Under the session's lock, so that no batch for it is half-way through.
  const Locked session = acquire(owner, id);
  if (!store_.delete_session(owner, session->record.id)) throw not_found("no session " + id);
  session->ended = true;
  evict(*session.session, session->record.id);
}

nlohmann::json SessionService::ingest_batch(const std::string& owner, const std::string& id,
                                            std::string_view body) {
  const formats::ParsedBatch batch = formats::parse_batch(body, limits_.max_samples_per_batch);
  const Locked session = acquire(owner, id);
  return ingest_locked(*session.session, batch);
}

nlohmann::json SessionService::ingest_locked(Live& session, const formats::ParsedBatch& batch) {
  if (session.ended) throw conflict("session " + public_id(session.record.id) + " has ended");
  core::Pipeline& pipeline = *session.pipeline;
  if (session.seqs.contains(batch.seq)) {
    // A retry of a batch already stored: acknowledged again, applied once.
    return {{"seq", batch.seq},
            {"duplicate", true},
            {"accepted_samples", 0},
            {"steps", pipeline.steps().size()}};
  }
  const bool in_order = session.seqs.empty() || batch.seq > *session.seqs.rbegin();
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
  const std::size_t steps_before = pipeline.steps().size();
  try {
    if (in_order) {
      pipeline.add(batch.samples);
      write.new_steps.assign(pipeline.steps().begin() + static_cast<std::ptrdiff_t>(steps_before),
                             pipeline.steps().end());
      write.new_track_points = pipeline.take_track_points();
      session.seqs.insert(batch.seq);
      write.summary_json = summary_json(session).dump();
      if (!store_.append_batch(write)) throw unavailable("batch stored concurrently");
      session.record.summary_json = std::move(write.summary_json);
    } else {
      // A batch that fills a gap: store it, then recompute the session in sequence order.
      write.summary_json = session.record.summary_json;
      if (!store_.append_batch(write)) throw unavailable("batch stored concurrently");
      rebuild(session);
      session.record.summary_json = summary_json(session).dump();
      store_.replace_results(session.record.id, session.record.settings_json, pipeline.steps(),
                             pipeline.take_track_points(), session.record.summary_json);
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
  session.changed.notify_all();

  const core::PipelineSummary summary = pipeline.summary();
  std::int64_t missing_count = 0;
  return {{"seq", batch.seq},
          {"duplicate", false},
          {"accepted_samples", batch.samples.size()},
          {"duplicate_timestamps", batch.duplicates},
          {"new_steps", pipeline.steps().size() - std::min(steps_before, pipeline.steps().size())},
          {"steps", summary.steps},
          {"distance_m", summary.distance_m},
          {"position_m", {{"x", summary.position_m.x()}, {"y", summary.position_m.y()}}},
          {"late_samples", summary.late_samples},
          {"missing_seqs", missing_seqs(session.seqs, &missing_count)},
          {"missing_count", missing_count}};
}

nlohmann::json SessionService::upload_recording(const std::string& owner, const std::string& id,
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
  return session_json(*session.session);
}

void SessionService::finish_locked(Live& session) {
  if (session.ended) return;
  session.ended = true;
  const std::size_t steps_before = session.pipeline->steps().size();
  session.pipeline->finish();
  const std::vector<core::Step>& all = session.pipeline->steps();
  try {
    store_.append_results(session.record.id,
                          {all.begin() + static_cast<std::ptrdiff_t>(steps_before), all.end()},
                          session.pipeline->take_track_points(), summary_json(session).dump());
  } catch (...) {
    evict(session, session.record.id);
    throw;
  }
  session.record.summary_json = summary_json(session).dump();
  session.changed.notify_all();
}

nlohmann::json SessionService::end_session(const std::string& owner, const std::string& id) {
  const Locked session = acquire(owner, id);
  finish_locked(*session.session);
  return session_json(*session.session);
}

nlohmann::json SessionService::reprocess(const std::string& owner, const std::string& id,
                                         const nlohmann::json& body) {
  if (!body.is_object() || !body.contains("settings") || body.size() != 1) {
    throw formats::FieldError("/settings", "expected {\"settings\": {...}}");
  }
  const SessionSettings requested = settings_from_json(body["settings"], "/settings");
  const Locked session = acquire(owner, id);
  const std::optional<storage::DeviceRecord> profile = device(owner, session->record.device_id);
  std::optional<core::Calibration> device_calibration;
  if (profile && !profile->calibration_json.empty()) {
    device_calibration =
        formats::calibration_from_json(nlohmann::json::parse(profile->calibration_json));
  }
  session->settings = resolve_settings(requested, profile ? profile->step_length_m : std::nullopt,
                                       device_calibration);
  session->record.settings_json = resolved_to_json(session->settings).dump();
  try {
    rebuild(*session.session);
    store_.replace_results(session->record.id, session->record.settings_json,
                           session->pipeline->steps(), session->pipeline->take_track_points(),
                           summary_json(*session.session).dump());
  } catch (...) {
    evict(*session.session, session->record.id);
    throw;
  }
  session->record.summary_json = summary_json(*session.session).dump();
  session->changed.notify_all();
  return session_json(*session.session);
}

std::vector<core::Step> SessionService::steps(const std::string& owner, const std::string& id,
                                              std::uint64_t since_index, std::size_t limit) {
  const std::string key = storage_key(owner, id);
  if (!store_.find_session(owner, key)) throw not_found("no session " + id);
  return store_.load_steps(key, since_index, limit);
}

std::vector<core::TrackPoint> SessionService::track(const std::string& owner, const std::string& id,
                                                    std::int64_t since_t_ns, std::size_t limit) {
  const std::string key = storage_key(owner, id);
  if (!store_.find_session(owner, key)) throw not_found("no session " + id);
  return store_.load_track(key, since_t_ns, limit);
}

nlohmann::json SessionService::signal(const std::string& owner, const std::string& id,
                                      std::optional<std::int64_t> from_t_ns,
                                      std::optional<std::int64_t> to_t_ns,
                                      std::int64_t default_window_ns) {
  const std::optional<storage::SessionRecord> record =
      store_.find_session(owner, storage_key(owner, id));
  if (!record) throw not_found("no session " + id);
  const core::PipelineSettings settings =
      resolved_from_json(nlohmann::json::parse(record->settings_json)).pipeline();
  const bool adaptive = settings.step_detection == core::StepDetection::kAdaptive;
  // The accelerometer alone decides the smoothed magnitude and the adaptive detector's band, so a
  // replay of that stream in sequence order (within a sensor, timestamps never go backwards)
  // reproduces what the detector saw.
  core::Smoother smoother(settings.accel_smoothing);
  core::AdaptiveStepDetector detector(settings.adaptive_steps);
  nlohmann::json points = nlohmann::json::array();
  bool started = false;
  std::int64_t from = from_t_ns.value_or(0);
  std::int64_t to = to_t_ns.value_or(0);
  bool done = false;
  for (const storage::BatchRecord& batch : store_.load_batches(record->id)) {
    for (const core::Sample& sample : formats::unpack_samples(batch.payload)) {
      if (sample.sensor != core::Sensor::kAccelerometer) continue;
      if (!started) {
        started = true;
        if (!from_t_ns) from = sample.t_ns;
        if (!to_t_ns) to = from + default_window_ns;
      }
      if (sample.t_ns > to) {
        done = true;
        break;
      }
      const Eigen::Vector3d accel_mps2 =
          core::apply(settings.calibration.accelerometer, sample.value);
      const double smoothed_mps2 = smoother.update(sample.t_ns, accel_mps2).norm();
      // The levels the detector compares this sample with: arming above, a step below.
      double arm_mps2 = settings.steps.threshold_mps2;
      double release_mps2 = settings.steps.threshold_mps2;
      if (adaptive) {
        detector.update(sample.t_ns, smoothed_mps2);
        const core::AdaptiveStepDetector::State& band = detector.state();
        arm_mps2 = band.mean_mps2 + settings.adaptive_steps.k_sigma * band.sigma_mps2;
        release_mps2 = band.mean_mps2 - settings.adaptive_steps.release_sigma * band.sigma_mps2;
      }
      if (sample.t_ns >= from) {
        points.push_back({sample.t_ns, accel_mps2.norm(), smoothed_mps2, arm_mps2, release_mps2});
      }
    }
    if (done) break;
  }
  nlohmann::json steps = nlohmann::json::array();
  if (started) {
    for (const core::Step& step : store_.load_steps(record->id, 0, SIZE_MAX)) {
      if (step.t_ns > to) break;
      if (step.t_ns >= from) steps.push_back({{"index", step.index}, {"t_ns", step.t_ns}});
    }
  }
  nlohmann::json detection = {{"kind", adaptive ? "adaptive" : "threshold"}};
  if (adaptive) {
    const core::AdaptiveStepDetectorSettings& a = settings.adaptive_steps;
    detection.update({{"window_s", a.window_s},
                      {"k_sigma", a.k_sigma},
                      {"release_sigma", a.release_sigma},
                      {"min_sigma_mps2", a.min_sigma_mps2},
                      {"min_interval_s", a.min_interval_s},
                      {"max_interval_s", a.max_interval_s}});
  } else {
    detection.update({{"threshold_mps2", settings.steps.threshold_mps2},
                      {"min_interval_s", settings.steps.min_interval_s}});
  }
  return {{"session_id", id},
          {"from_t_ns", from},
          {"to_t_ns", to},
          {"detection", detection},
          {"smoothing",
           {{"window_samples", settings.accel_smoothing.window_samples},
            {"window_s", settings.accel_smoothing.window_s}}},
          {"columns", {"t_ns", "raw_mps2", "smoothed_mps2", "arm_mps2", "release_mps2"}},
          {"points", points},
          {"steps", steps}};
}

nlohmann::json SessionService::summary(const std::string& owner, const std::string& id) {
  const std::optional<storage::SessionRecord> record =
      store_.find_session(owner, storage_key(owner, id));
  if (!record) throw not_found("no session " + id);
  const nlohmann::json summary = nlohmann::json::parse(record->summary_json);
  const nlohmann::json settings = nlohmann::json::parse(record->settings_json);
  const nlohmann::json& velocity = summary["ins"]["velocity_mps"];
  const double speed_mps = std::hypot(velocity["x"].get<double>(), velocity["y"].get<double>(),
                                      velocity["z"].get<double>());
  // Sessions stored before the Weinberg model have no step_length_model: they were constant.
  const std::string model = settings.value("step_length_model", "constant");
  const std::int64_t steps = summary["steps"].get<std::int64_t>();
  nlohmann::json step_length_m = settings["step_length_m"];
  if (model != "constant") {
    step_length_m =
        steps > 0 ? nlohmann::json(summary["distance_m"].get<double>() / static_cast<double>(steps))
                  : nlohmann::json();
  }
  // The paper's final table: step mode beside the pure inertial solution.
  return {{"session_id", id},
          {"mode", settings["requested"]["mode"]},
          {"step_length_model", model},
          {"step_length_m", step_length_m},
          {"duration_s", summary["duration_s"]},
          {"step_mode",
           {{"steps", summary["steps"]},
            {"distance_m", summary["distance_m"]},
            {"position_m", summary["position_m"]}}},
          {"ins",
           {{"position_m", summary["ins"]["position_m"]},
            {"velocity_mps", velocity},
            {"speed_mps", speed_mps},
            {"distance_from_start_m", summary["ins"]["distance_from_start_m"]}}},
          {"heading", summary["heading"]},
          {"streams", summary["streams"]},
          {"status", summary.value("status", "active")}};
}

std::optional<Anchor> SessionService::anchor(const std::string& owner, const std::string& id) {
  const std::optional<storage::SessionRecord> record =
      store_.find_session(owner, storage_key(owner, id));
  if (!record) throw not_found("no session " + id);
  return resolved_from_json(nlohmann::json::parse(record->settings_json)).requested.anchor;
}

nlohmann::json SessionService::calibrate_step_length(const std::string& owner,
                                                     const std::string& id,
                                                     const nlohmann::json& body) {
  if (!body.is_object())
    throw formats::FieldError("", "expected {\"distance_m\": ..., \"store\": true}");
  for (const auto& [key, value] : body.items()) {
    if (key != "distance_m" && key != "store") {
      throw formats::FieldError("/" + key, "unknown field; expected distance_m, store");
    }
  }
  if (!body.contains("distance_m") || !body["distance_m"].is_number() ||
      !(body["distance_m"].get<double>() > 0.0) ||
      !std::isfinite(body["distance_m"].get<double>())) {
    throw formats::FieldError("/distance_m",
                              "expected the true distance walked, a positive number of metres");
  }
  if (body.contains("store") && !body["store"].is_boolean()) {
    throw formats::FieldError("/store", "expected true or false");
  }
  const double distance_m = body["distance_m"].get<double>();
  const bool store = body.value("store", false);
  const std::optional<storage::SessionRecord> record =
      store_.find_session(owner, storage_key(owner, id));
  if (!record) throw not_found("no session " + id);
  const auto steps = nlohmann::json::parse(record->summary_json)["steps"].get<std::int64_t>();
  if (steps == 0) throw unprocessable("the session has no steps to divide the distance by", "");
  // The paper's method: the distance of a walk of known length divided by the steps counted.
  const double step_length_m = distance_m / static_cast<double>(steps);
  bool stored = false;
  if (store && !record->device_id.empty()) {
    storage::DeviceRecord profile =
        store_.find_device(owner, record->device_id).value_or(storage::DeviceRecord{});
    profile.owner = owner;
    profile.device_id = record->device_id;
    profile.step_length_m = step_length_m;
    profile.updated_at_ms = now_ms_();
    store_.put_device(profile);
    stored = true;
  }
  return {{"session_id", id},
          {"steps", steps},
          {"distance_m", distance_m},
          {"step_length_m", step_length_m},
          {"device_id", record->device_id},
          {"stored", stored}};
}

namespace {

nlohmann::json device_json(const storage::DeviceRecord& profile) {
  return {{"device_id", profile.device_id},
          {"step_length_m",
           profile.step_length_m ? nlohmann::json(*profile.step_length_m) : nlohmann::json()},
          {"calibration", profile.calibration_json.empty()
                              ? nlohmann::json()
                              : nlohmann::json::parse(profile.calibration_json)},
          {"updated_at_ms", profile.updated_at_ms}};
}

}  // namespace

nlohmann::json SessionService::get_device(const std::string& owner, const std::string& device_id) {
  const std::optional<storage::DeviceRecord> profile = store_.find_device(owner, device_id);
  if (!profile) throw not_found("no profile for device " + device_id);
  return device_json(*profile);
}

nlohmann::json SessionService::put_device_calibration(const std::string& owner,
                                                      const std::string& device_id,
                                                      const nlohmann::json& body) {
  const core::Calibration calibration = formats::calibration_from_json(body);
  storage::DeviceRecord profile =
      store_.find_device(owner, device_id).value_or(storage::DeviceRecord{});
  profile.owner = owner;
  profile.device_id = device_id;
  profile.calibration_json = formats::calibration_to_json(calibration).dump();
  profile.updated_at_ms = now_ms_();
  store_.put_device(profile);
  return device_json(profile);
}

nlohmann::json SessionService::estimate_device_calibration(const std::string& owner,
                                                           const std::string& device_id,
                                                           std::string_view body, bool store) {
  const formats::ParsedBatch recording =
      formats::parse_batch(body, limits_.max_samples_per_batch, false);
  std::vector<core::Sample> accel;
  std::vector<core::Sample> gyro;
  for (const core::Sample& sample : recording.samples) {
    if (sample.sensor == core::Sensor::kAccelerometer) accel.push_back(sample);
    if (sample.sensor == core::Sensor::kGyroscope) gyro.push_back(sample);
  }
  if (accel.empty())
    throw formats::FieldError("/accelerometer", "required: the still recording's samples");
  const std::vector<core::StillSegment> segments = core::find_still_segments(accel, {});
  if (segments.empty()) {
    throw unprocessable("no still stretch of at least 1 s: lay the phone down and keep it still",
                        "/accelerometer");
  }
  core::Calibration calibration;
  nlohmann::json segments_json = nlohmann::json::array();
  std::vector<Eigen::Vector3d> means;
  Eigen::Vector3d gyro_bias_sum = Eigen::Vector3d::Zero();
  double gyro_weight = 0.0;
  for (const core::StillSegment& segment : segments) {
    means.push_back(segment.mean);
    segments_json.push_back(
        {{"start_t_ns", segment.start_t_ns},
         {"end_t_ns", segment.end_t_ns},
         {"accel_mean_mps2", {segment.mean.x(), segment.mean.y(), segment.mean.z()}}});
    if (const std::optional<Eigen::Vector3d> bias =
            core::estimate_gyro_bias(gyro, segment.start_t_ns, segment.end_t_ns)) {
      const auto weight = static_cast<double>(segment.sample_count);
      gyro_bias_sum += weight * *bias;
      gyro_weight += weight;
    }
  }
  nlohmann::json result = {{"device_id", device_id}, {"still_segments", segments_json}};
  if (gyro_weight > 0.0) calibration.gyroscope.bias = gyro_bias_sum / gyro_weight;
  result["gyroscope_estimated"] = gyro_weight > 0.0;
  const std::optional<core::AxisCalibration> accel_calibration =
      core::estimate_accel_calibration(means, core::kStandardGravityMps2);
  if (accel_calibration) calibration.accelerometer = *accel_calibration;
  result["accelerometer_estimated"] = accel_calibration.has_value();
  if (!accel_calibration) {
    result["accelerometer_note"] =
        "needs at least six still positions covering both faces of every axis";
  }
  result["calibration"] = formats::calibration_to_json(calibration);
  result["stored"] = store;
  if (store) put_device_calibration(owner, device_id, result["calibration"]);
  return result;
}

StepUpdate SessionService::wait_for_steps(const std::string& owner, const std::string& id,
                                          std::uint64_t since_index,
                                          std::chrono::milliseconds timeout) {
  Locked session = acquire(owner, id);
  Live& live = *session.session;
  live.changed.wait_for(session.lock, timeout, [&] {
    return shutting_down_ || live.ended || live.evicted ||
           live.pipeline->steps().size() > since_index;
  });
  StepUpdate update;
  update.ended = live.ended || shutting_down_;
  if (!live.evicted) {
    const std::vector<core::Step>& all = live.pipeline->steps();
    if (all.size() > since_index) {
      update.steps.assign(all.begin() + static_cast<std::ptrdiff_t>(since_index), all.end());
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
  }
}

bool SessionService::is_shutting_down() const { return shutting_down_; }

}  // namespace pedonav::service
