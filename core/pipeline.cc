#include "core/pipeline.h"

#include <algorithm>
#include <cmath>

namespace pedonav::core {

std::optional<Mode> parse_mode(std::string_view name) {
  if (name == "default") return Mode::kDefault;
  if (name == "paper") return Mode::kPaper;
  return std::nullopt;
}

std::string_view mode_name(Mode mode) { return mode == Mode::kPaper ? "paper" : "default"; }

PipelineSettings settings_for(Mode mode) {
  PipelineSettings settings;
  settings.mode = mode;
  if (mode == Mode::kPaper) {
    settings.accel_smoothing = {.window_samples = 11, .window_s = 0.0};
    settings.gyro_smoothing = SmootherSettings{.window_samples = 11, .window_s = 0.0};
    settings.attitude.initial = InitialAttitude::kIdentity;
    settings.steps = {.threshold_mps2 = 10.8, .min_interval_s = 0.0};
  } else {
    // 0.22 s is the paper's 11 samples at its 50 Hz, kept for any rate.
    settings.accel_smoothing = {.window_samples = 11, .window_s = 0.22};
    settings.gyro_smoothing.reset();
    settings.attitude.initial = InitialAttitude::kFromGravity;
    settings.attitude.tilt_correction_s = 2.0;
    settings.step_detection = StepDetection::kAdaptive;
    // Fitted on all sets of ../shared/data by `pedonav eval --cross-validate` (docs/accuracy.md).
    settings.adaptive_steps.k_sigma = 0.25;
    settings.adaptive_steps.release_sigma = 0.4;
    settings.adaptive_steps.confirm_steps = 4;
    settings.adaptive_steps.weak_confirm_steps = 12;
    settings.adaptive_steps.regularity = 1.6;
    settings.adaptive_steps.off_beat_steps = 3;
    settings.adaptive_steps.min_interval_fraction = 0.5;
    settings.step_length_model = StepLengthModel::kWeinberg;
    settings.weinberg_k = 0.494;
  }
  return settings;
}

std::string_view step_length_model_name(StepLengthModel model) {
  switch (model) {
    case StepLengthModel::kConstant:
      return "constant";
    case StepLengthModel::kWeinberg:
      return "weinberg";
    case StepLengthModel::kCadence:
      return "cadence";
  }
  return "constant";
}

void set_constant_step_length(PipelineSettings& settings, double step_length_m) {
  settings.step_length_model = StepLengthModel::kConstant;
  settings.step_length_m = step_length_m;
}

double weinberg_length_m(double k, double range_mps2) {
  return k * std::sqrt(std::sqrt(std::max(range_mps2, 0.0)));
}

double CadenceStepLength::length_m(double frequency_hz, double range_mps2) const {
  return base_m + per_hz_m * frequency_hz + weinberg_length_m(per_range_root4_m, range_mps2);
}

double StreamStats::mean_rate_hz() const {
  if (samples < 2 || last_t_ns <= first_t_ns) return 0.0;
  return static_cast<double>(samples - 1) / ns_to_s(last_t_ns - first_t_ns);
}

Pipeline::Pipeline(const PipelineSettings& settings)
    : settings_(settings),
      merger_(settings.merge),
      accel_smoother_(settings.accel_smoothing),
      gyro_smoother_(settings.gyro_smoothing.value_or(SmootherSettings{})),
      attitude_(settings.attitude),
      ins_(settings.ins),
      detector_(settings.steps),
      adaptive_detector_(settings.adaptive_steps),
      track_interval_ns_(static_cast<std::int64_t>(settings.track_interval_s * kNsPerS)) {}

void Pipeline::add(const Sample& sample) {
  Sample calibrated = sample;
  if (sample.sensor == Sensor::kAccelerometer) {
    calibrated.value = apply(settings_.calibration.accelerometer, sample.value);
  } else if (sample.sensor == Sensor::kGyroscope) {
    calibrated.value = apply(settings_.calibration.gyroscope, sample.value);
  }
  merger_.push(calibrated);
  while (const std::optional<Sample> next = merger_.pop()) process(*next);
}

void Pipeline::add(std::span<const Sample> samples) {
  for (const Sample& sample : samples) add(sample);
}

void Pipeline::finish() {
  while (const std::optional<Sample> next = merger_.pop_flush()) process(*next);
  // The end of the recording is a track point even when it falls inside the interval.
  if (has_track_ && latest_track_.t_ns > pending_track_last_t_ns_) {
    record_latest_track_point();
  }
}

void Pipeline::process(const Sample& sample) {
  StreamStats& stream = streams_[static_cast<std::size_t>(sample.sensor)];
  if (stream.samples == 0) stream.first_t_ns = sample.t_ns;
  stream.last_t_ns = sample.t_ns;
  ++stream.samples;

  if (sample.sensor == Sensor::kAccelerometer) {
    process_accelerometer(sample);
  } else if (sample.sensor == Sensor::kGyroscope) {
    process_gyroscope(sample);
  } else if (sample.sensor == Sensor::kMagnetometer) {
    attitude_.observe_magnetic(sample.t_ns, sample.value);
  }
}

void Pipeline::process_accelerometer(const Sample& sample) {
  const Eigen::Vector3d accel_mps2 = accel_smoother_.update(sample.t_ns, sample.value);
  if (!attitude_.state().initialized &&
      (settings_.attitude.initial == InitialAttitude::kIdentity || accel_smoother_.state().full)) {
    attitude_.initialize(accel_mps2);
  }
  attitude_.observe_gravity(sample.t_ns, accel_mps2);
  if (attitude_.state().initialized) {
    ins_.update(sample.t_ns, attitude_.world_from_body(), accel_mps2);
  }
  const double magnitude_mps2 = accel_mps2.norm();
  int new_steps = 0;
  double length_m = settings_.step_length_m;
  if (settings_.step_detection == StepDetection::kThreshold) {
    new_steps = detector_.update(sample.t_ns, magnitude_mps2) ? 1 : 0;
  } else {
    new_steps = adaptive_detector_.update(sample.t_ns, magnitude_mps2, attitude_.heading_rad());
  }
  if (signal_observer_) signal_observer_(signal_point(sample, magnitude_mps2));
  for (int i = 0; i < new_steps; ++i) {
    // Steps confirmed together (a walk's first ones) keep their own times, headings and lengths.
    std::int64_t step_t_ns = sample.t_ns;
    double heading_rad = attitude_.heading_rad();
    if (settings_.step_detection == StepDetection::kAdaptive) {
      const DetectedStep& detected = adaptive_detector_.step(i);
      step_t_ns = detected.t_ns;
      heading_rad = detected.heading_rad;
      length_m = adaptive_step_length_m(detected);
    }
    steps_.push_back(positioner_.advance(step_t_ns, heading_rad, length_m));
  }
  latest_track_ = {sample.t_ns,
                   attitude_.heading_rad(),
                   positioner_.state().position_m,
                   ins_.state().position_m,
                   ins_.state().velocity_mps,
                   magnitude_mps2};
  if (!has_track_ || sample.t_ns - pending_track_last_t_ns_ >= track_interval_ns_) {
    record_latest_track_point();
  }
}

SignalPoint Pipeline::signal_point(const Sample& sample, double smoothed_mps2) const {
  SignalPoint point{sample.t_ns, sample.value.norm(), smoothed_mps2, settings_.steps.threshold_mps2,
                    settings_.steps.threshold_mps2};
  if (settings_.step_detection == StepDetection::kAdaptive) {
    const AdaptiveStepDetector::State& band = adaptive_detector_.state();
    point.arm_mps2 = band.mean_mps2 + settings_.adaptive_steps.k_sigma * band.sigma_mps2;
    point.release_mps2 = band.mean_mps2 - settings_.adaptive_steps.release_sigma * band.sigma_mps2;
  }
  return point;
}

double Pipeline::adaptive_step_length_m(const DetectedStep& step) const {
  const double range_mps2 = step.peak_mps2 - step.trough_mps2;
  switch (settings_.step_length_model) {
    case StepLengthModel::kConstant:
      return settings_.step_length_m;
    case StepLengthModel::kWeinberg:
      return weinberg_length_m(settings_.weinberg_k, range_mps2);
    case StepLengthModel::kCadence: {
      const AdaptiveStepDetectorSettings& limits = settings_.adaptive_steps;
      const double interval_s =
          std::clamp(step.interval_s, limits.min_interval_s, limits.max_interval_s);
      return settings_.cadence.length_m(1.0 / interval_s, range_mps2);
    }
  }
  return settings_.step_length_m;
}

void Pipeline::record_latest_track_point() {
  pending_track_.push_back(latest_track_);
  pending_track_last_t_ns_ = latest_track_.t_ns;
  has_track_ = true;
}

bool Pipeline::forget_steps(std::size_t keep, std::size_t capacity) {
  keep = std::min(keep, steps_.size());
  std::vector<Step> kept;
  kept.reserve(std::max(keep, capacity));
  kept.assign(steps_.end() - static_cast<std::ptrdiff_t>(keep), steps_.end());
  const bool forgot = kept.size() < steps_.size();
  steps_.swap(kept);
  return forgot;
}

std::vector<TrackPoint> Pipeline::take_track_points() {
  std::vector<TrackPoint> points;
  points.swap(pending_track_);
  return points;
}

void Pipeline::process_gyroscope(const Sample& sample) {
  const Eigen::Vector3d gyro_radps =
      settings_.gyro_smoothing ? gyro_smoother_.update(sample.t_ns, sample.value) : sample.value;
  attitude_.update(sample.t_ns, gyro_radps);
}

PipelineSummary Pipeline::summary() const {
  PipelineSummary summary;
  const StepPositioner::State& track = positioner_.state();
  summary.steps = track.steps;
  summary.distance_m = track.distance_m;
  summary.position_m = {track.position_m.x(), track.position_m.y(), 0.0};
  summary.step_heading = track.heading;
  summary.heading_rad = attitude_.heading_rad();
  summary.heading_available = attitude_.state().updates > 0;
  summary.ins = ins_.state();
  summary.streams = streams_;
  bool any = false;
  for (const StreamStats& stream : streams_) {
    if (stream.samples == 0) continue;
    summary.first_t_ns = any ? std::min(summary.first_t_ns, stream.first_t_ns) : stream.first_t_ns;
    summary.last_t_ns = any ? std::max(summary.last_t_ns, stream.last_t_ns) : stream.last_t_ns;
    any = true;
  }
  summary.duration_s = ns_to_s(summary.last_t_ns - summary.first_t_ns);
  summary.late_samples = merger_.state().late;
  summary.gaps = attitude_.state().gaps + ins_.state().gaps;
  return summary;
}

}  // namespace pedonav::core
