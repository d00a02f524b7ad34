#pragma once

#include <array>
#include <optional>
#include <span>
#include <string_view>
#include <vector>

#include "core/attitude.h"
#include "core/calibration.h"
#include "core/ins.h"
#include "core/sample.h"
#include "core/smoother.h"
#include "core/step_detector.h"
#include "core/step_positioner.h"
#include "core/stream_merger.h"

namespace pedonav::core {

enum class Mode { kDefault, kPaper };
std::optional<Mode> parse_mode(std::string_view name);
std::string_view mode_name(Mode mode);

// Everything that decides a session's result. Build it with settings_for(mode), then override.
struct PipelineSettings {
  Mode mode = Mode::kDefault;
  Calibration calibration;  // identity unless a preset or device profile is given
  StreamMergerSettings merge;
  SmootherSettings accel_smoothing;
  std::optional<SmootherSettings> gyro_smoothing;  // none: the gyroscope is integrated raw
  AttitudeSettings attitude;
  InertialNavigatorSettings ins;
  StepDetectorSettings steps;
  double step_length_m = 0.75;    // the paper's d, found by walking a known distance
  double track_interval_s = 0.1;  // spacing of track points; 0 records one per accelerometer sample
};

// kPaper: the paper exactly (11-sample moving average on both sensors, T = 10.8 m/s², no minimum
// step interval, attitude starting at identity). kDefault: windows in seconds, a 0.3 s minimum
// step interval, tilt initialised from gravity, raw gyroscope.
PipelineSettings settings_for(Mode mode);

// Per-sensor counts and time span of what the pipeline has processed.
struct StreamStats {
  std::uint64_t samples = 0;
  std::int64_t first_t_ns = 0;
  std::int64_t last_t_ns = 0;
  double mean_rate_hz() const;
};

struct PipelineSummary {
  std::uint64_t steps = 0;
  double distance_m = 0.0;
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();  // step mode; z stays 0
  double duration_s = 0.0;
  std::int64_t first_t_ns = 0;
  std::int64_t last_t_ns = 0;
  bool heading_available = false;  // false without a gyroscope: the track is then a straight line
  double heading_rad = 0.0;        // current, in (−π, π]
  HeadingStats step_heading;       // over the steps, unwrapped
  InertialNavigator::State ins;
  std::array<StreamStats, kSensorCount> streams;
  std::uint64_t late_samples = 0;  // dropped by the merger: older than samples already processed
  std::uint64_t gaps = 0;          // pauses not integrated (attitude + INS)
};

// The state of both solutions at one instant, sampled every track_interval_s for plots: the
// paper's figures of heading, step-mode and INS position over time, and the step signal.
struct TrackPoint {
  std::int64_t t_ns = 0;
  double heading_rad = 0.0;
  Eigen::Vector2d position_m = Eigen::Vector2d::Zero();  // step mode
  Eigen::Vector3d ins_position_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d ins_velocity_mps = Eigen::Vector3d::Zero();
  double accel_magnitude_mps2 = 0.0;  // smoothed, the signal the step threshold is applied to
};

// One session's dead reckoning: calibrate → merge the sensor streams in time order → smooth →
// attitude (gyroscope) and INS / step detection / step positioning (accelerometer). Feed samples in
// any batch sizes: the result depends only on the sequence of samples, bit for bit. Samples are
// held back until every expected sensor has caught up (StreamMergerSettings); finish() releases
// the rest at the end of a recording. A copy forks the session exactly.
class Pipeline {
 public:
  explicit Pipeline(const PipelineSettings& settings = settings_for(Mode::kDefault));

  void add(const Sample& sample);
  void add(std::span<const Sample> samples);
  void finish();

  const std::vector<Step>& steps() const { return steps_; }
  // Track points recorded since the previous call; a long session need not keep them in memory.
  std::vector<TrackPoint> take_track_points();
  PipelineSummary summary() const;
  const PipelineSettings& settings() const { return settings_; }

 private:
  void process(const Sample& sample);
  void process_accelerometer(const Sample& sample);
  void process_gyroscope(const Sample& sample);
  void record_latest_track_point();

  PipelineSettings settings_;
  StreamMerger merger_;
  Smoother accel_smoother_;
  Smoother gyro_smoother_;
  AttitudeEstimator attitude_;
  InertialNavigator ins_;
  StepDetector detector_;
  StepPositioner positioner_;
  std::vector<Step> steps_;
  std::vector<TrackPoint> pending_track_;
  TrackPoint latest_track_;  // at the latest accelerometer sample
  std::int64_t track_interval_ns_ = 0;
  std::int64_t pending_track_last_t_ns_ = 0;
  bool has_track_ = false;
  std::array<StreamStats, kSensorCount> streams_;
};

}  // namespace pedonav::core
