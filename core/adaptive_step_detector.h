#pragma once

#include <array>
#include <cstdint>

namespace pedonav::core {

struct AdaptiveStepDetectorSettings {
  double window_s = 2.0;        // time constant of the running mean and variance
  double k_sigma = 0.4;         // arm: the magnitude rises this many σ above the running mean
  double release_sigma = 0.4;   // step: it then falls this many σ below the running mean
  double min_sigma_mps2 = 0.1;  // below this spread the phone is still: no steps
  // Below this spread a walk is gentle, or not a walk (handling the phone, a vehicle): it starts
  // only after weak_confirm_steps regular candidates instead of confirm_steps.
  double weak_sigma_mps2 = 0.4;
  double min_interval_s = 0.3;  // fastest plausible cadence (200 steps/min)
  double max_interval_s = 2.0;  // slower than this the walk has stopped
  // A walk starts with this many candidate steps at regular intervals (each within `regularity`
  // times their median); they are then counted together. 2: the second step confirms the first.
  int confirm_steps = 2;
  int weak_confirm_steps = 8;
  double regularity = 1.6;
  // During a walk a fall sooner than this fraction of the walk's recent step interval is a second
  // bump of the same step (a trouser pocket's thigh swing), not a step. 0: only min_interval_s.
  double min_interval_fraction = 0.0;
  // During a walk this many candidates in a row off its rhythm end it (0: only a pause does).
  int off_beat_steps = 0;
};

// One step the detector counted, with what a step-length model needs.
struct DetectedStep {
  std::int64_t t_ns = 0;
  double peak_mps2 = 0.0;    // highest magnitude of the step
  double trough_mps2 = 0.0;  // lowest magnitude since the step before
  double interval_s = 0.0;   // since the step before; a walk's first step: to its second
  double heading_rad = 0.0;  // as given to update() with the sample that completed it
};

// Step detection that adapts to placement and walking speed. A running mean μ and variance σ² of
// the smoothed accelerometer magnitude (exponential, with a time constant in seconds, so 50 and
// 500 Hz behave alike) set a hysteresis band: the detector arms when the magnitude rises above
// μ + k·σ and a candidate step completes when it falls back below μ − h·σ, at least
// min_interval_s after the previous one. While σ < min_sigma_mps2 (the phone lies still) nothing
// is counted. Walking is told by its rhythm more than by its energy: a walk starts only with
// confirm_steps candidates at regular intervals (weak_confirm_steps when any of them armed while
// σ < weak_sigma_mps2), so a lone bump or an irregular shaking is not counted while a gentle walk
// is; the pending candidates are then counted together with their own times. During a walk each
// candidate is a step, unless it comes sooner than min_interval_fraction of the walk's recent
// interval, or it is weak and off the walk's rhythm (then it may start the next walk). Shaking
// the phone at a walking rhythm still counts as steps.
class AdaptiveStepDetector {
 public:
  static constexpr int kMaxConfirmSteps = 16;

  struct State {
    std::uint64_t steps = 0;
    std::uint64_t rejected =
        0;  // falls inside the minimum interval, and candidates never confirmed
    std::int64_t last_step_t_ns = 0;
    double mean_mps2 = 0.0;
    double sigma_mps2 = 0.0;
    bool walking = false;
  };

  explicit AdaptiveStepDetector(const AdaptiveStepDetectorSettings& settings = {});

  // Returns the number of steps the sample at t_ns completes (0, or up to confirm_steps when it
  // confirms a walk); step(i) describes the i-th of them, oldest first. heading_rad is kept with
  // each candidate, so steps confirmed later still go where the walker was heading then.
  int update(std::int64_t t_ns, double magnitude_mps2, double heading_rad = 0.0);
  const DetectedStep& step(int i) const { return completed_[static_cast<std::size_t>(i)]; }
  void reset();
  const State& state() const { return state_; }

 private:
  // A fall that passed the minimum interval: a step of the walk, or a candidate for one.
  int on_candidate(std::int64_t t_ns, double magnitude_mps2, double heading_rad);
  int emit_pending();
  bool pending_is_rhythmic() const;

  AdaptiveStepDetectorSettings settings_;
  int confirm_steps_ = 2;
  int weak_confirm_steps_ = 8;
  bool weak_ = false;  // the current arm cycle began below weak_sigma_mps2
  std::int64_t min_interval_ns_ = 0;
  std::int64_t max_interval_ns_ = 0;
  double window_ns_ = 0.0;
  double variance_ = 0.0;
  std::int64_t last_t_ns_ = 0;
  bool has_last_ = false;
  bool armed_ = false;
  double peak_ = 0.0;
  double trough_ = 0.0;
  double recent_interval_ns_ = 0.0;  // during a walk: running mean of its step intervals
  int off_beat_run_ = 0;             // candidates of the walk in a row off its rhythm
  std::array<DetectedStep, kMaxConfirmSteps> pending_{};  // candidates of a walk not yet confirmed
  std::array<bool, kMaxConfirmSteps> pending_weak_{};     // armed below weak_sigma_mps2
  int pending_count_ = 0;
  std::array<DetectedStep, kMaxConfirmSteps> completed_{};  // by the latest update()
  State state_;
};

}  // namespace pedonav::core
