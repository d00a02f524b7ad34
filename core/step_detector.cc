#include "core/step_detector.h"

#include "core/sample.h"

namespace pedonav::core {

StepDetector::StepDetector(const StepDetectorSettings& settings)
    : settings_(settings),
      min_interval_ns_(static_cast<std::int64_t>(settings.min_interval_s * kNsPerS)) {}

bool StepDetector::update(std::int64_t t_ns, double magnitude_mps2) {
  const double threshold = settings_.threshold_mps2;
  const bool crossed_down =
      has_previous_ && previous_mps2_ > threshold && magnitude_mps2 < threshold;
  previous_mps2_ = magnitude_mps2;
  has_previous_ = true;
  if (!crossed_down) return false;

  const bool too_soon = state_.steps > 0 && t_ns - state_.last_step_t_ns < min_interval_ns_;
  if (too_soon) {
    ++state_.rejected;
    return false;
  }
  ++state_.steps;
  state_.last_step_t_ns = t_ns;
  return true;
}

void StepDetector::reset() { *this = StepDetector(settings_); }

}  // namespace pedonav::core
