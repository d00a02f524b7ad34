#pragma once

#include <cstdint>

namespace pedonav::core {

struct StepDetectorSettings {
  double threshold_mps2 = 10.8;  // T: on the smoothed accelerometer magnitude
  double min_interval_s = 0.3;   // fastest plausible cadence; 0 disables (the paper's rule)
};

// The paper's step rule on the smoothed accelerometer magnitude: a step is counted at sample i when
// a(i−1) > T and a(i) < T, i.e. when the magnitude falls back through the threshold after the
// impact peak of a stride. With min_interval_s > 0 a crossing closer than that to the previous
// step is ignored, which removes the double counts noise causes around T. Fails on placements whose
// peaks stay below T (bags, slow walking) and counts shaking as steps.
class StepDetector {
 public:
  struct State {
    std::uint64_t steps = 0;
    std::uint64_t rejected = 0;  // crossings inside the minimum interval
    std::int64_t last_step_t_ns = 0;
  };

  explicit StepDetector(const StepDetectorSettings& settings = {});

  // Returns true when the sample at t_ns completes a step.
  bool update(std::int64_t t_ns, double magnitude_mps2);
  void reset();
  const State& state() const { return state_; }

 private:
  StepDetectorSettings settings_;
  std::int64_t min_interval_ns_ = 0;
  double previous_mps2_ = 0.0;
  bool has_previous_ = false;
  State state_;
};

}  // namespace pedonav::core
