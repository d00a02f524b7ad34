#pragma once

#include <array>
#include <functional>
#include <optional>
#include <span>
#include <string_view>
#include <vector>

#include "core/adaptive_step_detector.h"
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
enum class StepDetection {
  kThreshold,  // the paper's fall through a fixed T (StepDetectorSettings)
  kAdaptive,   // hysteresis around a running mean ± k·σ (AdaptiveStepDetectorSettings)
};

enum class StepLengthModel {
  kConstant,  // every step is step_length_m long (the paper; or a per-user calibration)
  kWeinberg,  // L = K·(a_max − a_min)^(1/4) on the step's smoothed magnitude, K = weinberg_k
  kCadence,   // L = a + b·f + c·(a_max − a_min)^(1/4), f the step frequency (CadenceStepLength)
};

// Step length from cadence and bounce: L = base_m + per_hz_m·f + per_range_root4_m·range^(1/4),
// f = 1 / (time since the previous step) in Hz, clamped to the detector's plausible cadences.
struct CadenceStepLength {
  double base_m = 0.0;
  double per_hz_m = 0.0;           // m per step/s
  double per_range_root4_m = 0.0;  // m per (m/s²)^(1/4), as Weinberg's K
  double length_m(double frequency_hz, double range_mps2) const;
};

struct PipelineSettings {
  Mode mode = Mode::kDefault;
  Calibration calibration;  // identity unless a preset or device profile is given
  StreamMergerSettings merge;
  SmootherSettings accel_smoothing;
  std::optional<SmootherSettings> gyro_smoothing;  // none: the gyroscope is integrated raw
  AttitudeSettings attitude;
  InertialNavigatorSettings ins;
  StepDetection step_detection = StepDetection::kThreshold;
  StepDetectorSettings steps;                   // kThreshold
  AdaptiveStepDetectorSettings adaptive_steps;  // kAdaptive
  StepLengthModel step_length_model = StepLengthModel::kConstant;
  // kConstant: the paper's d, found by walking a known distance. A caller that knows the user's
  // step length sets it and kConstant.
  double step_length_m = 0.75;
  // kWeinberg: m per (m/s²)^(1/4) of the range of the 0.22 s-smoothed magnitude. One global
  // constant, fitted once on ../shared/data (median of truth / estimate over the 18 recordings with
  // a known distance: navigine, ilc, ipin), not per recording, set or user.
  double weinberg_k = 0.48;
  CadenceStepLength cadence;      // kCadence
  double track_interval_s = 0.1;  // spacing of track points; 0 records one per accelerometer sample
};

// kPaper: the paper exactly (11-sample moving average on both sensors, T = 10.8 m/s², no minimum
// step interval, constant 0.75 m steps, attitude starting at identity). kDefault: windows in
// seconds, adaptive step detection, Weinberg step lengths, tilt initialised from gravity and
// corrected towards it (2 s time constant), raw gyroscope.
PipelineSettings settings_for(Mode mode);

std::string_view step_length_model_name(StepLengthModel model);  // constant, weinberg, cadence

// A known step length (the user's own, a device profile's): every step is that long, whatever the
// mode's model.
void set_constant_step_length(PipelineSettings& settings, double step_length_m);

// Weinberg's step length k·(a_max − a_min)^(1/4); a negative range counts as 0.
double weinberg_length_m(double k, double range_mps2);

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

// What the step detector saw at one accelerometer sample, after the merge (the paper's picture 1).
struct SignalPoint {
  std::int64_t t_ns = 0;
  double raw_mps2 = 0.0;       // |calibrated accelerometer|
  double smoothed_mps2 = 0.0;  // |smoothed|: the value the detector compares
  double arm_mps2 = 0.0;       // above it the detector arms (threshold T, or μ + k·σ)
  double release_mps2 = 0.0;   // below it an armed detector counts a step (T, or μ − h·σ)
};
using SignalObserver = std::function<void(const SignalPoint& point)>;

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

  // Called for every accelerometer sample the detector processes, in order; empty: not called.
  void set_signal_observer(SignalObserver observer) { signal_observer_ = std::move(observer); }

  // The steps kept in memory, oldest first: all of them unless forget_steps let go of the oldest.
  // Step::index counts from the start of the session either way.
  const std::vector<Step>& steps() const { return steps_; }
  std::uint64_t step_count() const { return positioner_.state().steps; }  // since the start
  // Keeps only the latest `keep` steps (all when fewer; a service's store holds the older ones)
  // in room for `capacity`, so that a long session's memory stays bounded. True when some went.
  bool forget_steps(std::size_t keep, std::size_t capacity);
  // Track points recorded since the previous call; a long session need not keep them in memory.
  std::vector<TrackPoint> take_track_points();
  PipelineSummary summary() const;
  std::uint64_t late_samples() const { return merger_.state().late; }  // as summary() has it
  // The time of the latest track point recorded (taken or not); nullopt before the first.
  std::optional<std::int64_t> last_track_point_t_ns() const {
    return has_track_ ? std::optional<std::int64_t>(pending_track_last_t_ns_) : std::nullopt;
  }
  const PipelineSettings& settings() const { return settings_; }

 private:
  void process(const Sample& sample);
  void process_accelerometer(const Sample& sample);
  void process_gyroscope(const Sample& sample);
  void record_latest_track_point();
  // The length of a step the adaptive detector counted, by the settings' model.
  double adaptive_step_length_m(const DetectedStep& step) const;
  // The detector's input and levels after it processed `sample` (calibrated, merged).
  SignalPoint signal_point(const Sample& sample, double smoothed_mps2) const;

  PipelineSettings settings_;
  StreamMerger merger_;
  Smoother accel_smoother_;
  Smoother gyro_smoother_;
  AttitudeEstimator attitude_;
  InertialNavigator ins_;
  StepDetector detector_;
  AdaptiveStepDetector adaptive_detector_;
  StepPositioner positioner_;
  SignalObserver signal_observer_;
  std::vector<Step> steps_;
  std::vector<TrackPoint> pending_track_;
  TrackPoint latest_track_;  // at the latest accelerometer sample
  std::int64_t track_interval_ns_ = 0;
  std::int64_t pending_track_last_t_ns_ = 0;
  bool has_track_ = false;
  std::array<StreamStats, kSensorCount> streams_;
};

}  // namespace pedonav::core
