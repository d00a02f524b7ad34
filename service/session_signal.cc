// SessionService: the step-detection signal of a window of a session, replayed from its stored
// raw batches.
#include <algorithm>

#include "formats/batch_codec.h"
#include "service/service_error.h"
#include "service/session_internals.h"
#include "service/session_service.h"

namespace pedonav::service {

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
  // The stored batches replayed in sequence order through a pipeline of the session's settings
  // reproduce what its detector saw, sample for sample: the same merge (samples it dropped as late
  // are not shown), smoothing and band. A walk's first step is confirmed by the second, up to
  // max_interval_s later, so the replay runs on that long past the window.
  const auto confirm_ns = static_cast<std::int64_t>(settings.adaptive_steps.max_interval_s * 1e9);
  core::Pipeline replay(settings);
  std::int64_t from = from_t_ns.value_or(0);
  std::int64_t to = to_t_ns.value_or(0);
  bool started = false;
  bool past_window = false;
  nlohmann::json points = nlohmann::json::array();
  replay.set_signal_observer([&](const core::SignalPoint& point) {
    if (!started) {
      started = true;
      if (!from_t_ns) from = point.t_ns;
      if (!to_t_ns) to = from + default_window_ns;
    }
    if (point.t_ns > to + confirm_ns) past_window = true;
    if (point.t_ns >= from && point.t_ns <= to) {
      points.push_back(
          {point.t_ns, point.raw_mps2, point.smoothed_mps2, point.arm_mps2, point.release_mps2});
    }
  });
  for (const storage::BatchRecord& batch : store_.load_batches(record->id)) {
    replay.add(formats::unpack_samples(batch.payload));
    if (past_window) break;
  }
  if (!past_window && is_ended(record->summary_json))
    replay.finish();  // as the session's own pipeline did
  nlohmann::json steps = nlohmann::json::array();
  for (const core::Step& step : replay.steps()) {
    if (step.t_ns > to) break;
    if (step.t_ns >= from) steps.push_back({{"index", step.index}, {"t_ns", step.t_ns}});
  }
  nlohmann::json detection = {{"kind", adaptive ? "adaptive" : "threshold"}};
  if (adaptive) {
    const core::AdaptiveStepDetectorSettings& a = settings.adaptive_steps;
    detection.update({{"window_s", a.window_s},
                      {"k_sigma", a.k_sigma},
                      {"release_sigma", a.release_sigma},
                      {"min_sigma_mps2", a.min_sigma_mps2},
                      {"weak_sigma_mps2", a.weak_sigma_mps2},
                      {"confirm_steps", a.confirm_steps},
                      {"weak_confirm_steps", a.weak_confirm_steps},
                      {"regularity", a.regularity},
                      {"min_interval_s", a.min_interval_s},
                      {"min_interval_fraction", a.min_interval_fraction},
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

}  // namespace pedonav::service
