#pragma once

#include <cstdint>

namespace pedonav::core {

struct AdaptiveStepDetectorSettings {
  double window_s = 2.0;        // time constant of the running mean and variance
  double k_sigma = 0.4;         // arm: the magnitude rises this many σ above the running mean
  double release_sigma = 0.4;   // step: it then falls this many σ below the running mean
  double min_sigma_mps2 = 0.4;  // below this spread the phone is still: no steps
  double min_interval_s = 0.3;  // fastest plausible cadence (200 steps/min)
  double max_interval_s = 2.0;  // slower than this the walk has stopped
};

// Step detection that adapts to placement and walking speed. A running mean μ and variance σ² of
// the smoothed accelerometer magnitude (exponential, with a time constant in seconds, so 50 and
// 500 Hz behave alike) set a hysteresis band: the detector arms when the magnitude rises above
// μ + k·σ and counts a step when it falls back below μ − h·σ, at least min_interval_s after the
// previous step. While σ < min_sigma_mps2 (the phone lies or is held still) nothing is counted. A
// walk is confirmed by its second step: a lone peak (a bump, picking the phone up) is not counted,
// and the first step of a walk is emitted together with the second. Shaking the phone at a walking
// rhythm still counts as steps; each step reports the magnitude's peak and trough for a step
// length model.
class AdaptiveStepDetector {
 public:
  struct State {
    std::uint64_t steps = 0;
    std::uint64_t rejected = 0;  // falls inside the minimum interval, and lone peaks
    std::int64_t last_step_t_ns = 0;
    std::int64_t first_step_t_ns = 0;  // when update() returns 2: the confirmed walk's first step
    double mean_mps2 = 0.0;
    double sigma_mps2 = 0.0;
    double peak_mps2 = 0.0;    // of the latest step
    double trough_mps2 = 0.0;  // lowest magnitude between the previous step and the latest
  };

  explicit AdaptiveStepDetector(const AdaptiveStepDetectorSettings& settings = {});

  // Returns the number of steps the sample at t_ns completes: 0, 1, or 2 when it confirms a walk.
  int update(std::int64_t t_ns, double magnitude_mps2);
  void reset();
  const State& state() const { return state_; }

 private:
  AdaptiveStepDetectorSettings settings_;
  std::int64_t min_interval_ns_ = 0;
  std::int64_t max_interval_ns_ = 0;
  double window_ns_ = 0.0;
  double variance_ = 0.0;
  std::int64_t last_t_ns_ = 0;
  std::int64_t candidate_t_ns_ = 0;  // latest counted or pending step
  bool has_last_ = false;
  bool armed_ = false;
  bool walking_ = false;  // the latest candidate was confirmed
  bool has_candidate_ = false;
  double peak_ = 0.0;
  double trough_ = 0.0;
  State state_;
};

}  // namespace pedonav::core
