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

}  // namespace pedonav::service
