#include "core/adaptive_step_detector.h"

#include <algorithm>
#include <cmath>

#include "core/sample.h"

namespace pedonav::core {

AdaptiveStepDetector::AdaptiveStepDetector(const AdaptiveStepDetectorSettings& settings)
    : settings_(settings),
      min_interval_ns_(static_cast<std::int64_t>(settings.min_interval_s * kNsPerS)),
      max_interval_ns_(static_cast<std::int64_t>(settings.max_interval_s * kNsPerS)),
      window_ns_(settings.window_s * kNsPerS) {}

int AdaptiveStepDetector::update(std::int64_t t_ns, double magnitude_mps2) {
  if (!has_last_) {
    has_last_ = true;
    last_t_ns_ = t_ns;
    state_.mean_mps2 = magnitude_mps2;
    peak_ = trough_ = magnitude_mps2;
    return 0;
  }
  const double dt_ns = static_cast<double>(std::max<std::int64_t>(t_ns - last_t_ns_, 0));
  const double alpha = dt_ns / (window_ns_ + dt_ns);
  const double deviation = magnitude_mps2 - state_.mean_mps2;
  const double mean = state_.mean_mps2 + alpha * deviation;
  const double variance = variance_ + alpha * (deviation * deviation - variance_);
  last_t_ns_ = t_ns;
  state_.mean_mps2 = mean;
  variance_ = variance;
  state_.sigma_mps2 = std::sqrt(variance);
  trough_ = std::min(trough_, magnitude_mps2);

  const bool moving = state_.sigma_mps2 >= settings_.min_sigma_mps2;
  if (!armed_) {
    if (moving && magnitude_mps2 > mean + settings_.k_sigma * state_.sigma_mps2) {
      armed_ = true;
      peak_ = magnitude_mps2;
    }
    return 0;
  }
  peak_ = std::max(peak_, magnitude_mps2);
  if (magnitude_mps2 >= mean - settings_.release_sigma * state_.sigma_mps2) return 0;
  armed_ = false;
  if (has_candidate_ && t_ns - candidate_t_ns_ < min_interval_ns_) {
    ++state_.rejected;
    return 0;
  }
  const bool continues = has_candidate_ && t_ns - candidate_t_ns_ <= max_interval_ns_;
  int steps = 0;
  if (continues) {
    steps = walking_ ? 1 : 2;
    if (!walking_) state_.first_step_t_ns = candidate_t_ns_;
    walking_ = true;
  } else {
    if (has_candidate_ && !walking_) ++state_.rejected;
    walking_ = false;
  }
  has_candidate_ = true;
  candidate_t_ns_ = t_ns;
  state_.peak_mps2 = peak_;
  state_.trough_mps2 = trough_;
  trough_ = magnitude_mps2;
  if (steps == 0) return 0;
  state_.steps += static_cast<std::uint64_t>(steps);
  state_.last_step_t_ns = t_ns;
  return steps;
}

void AdaptiveStepDetector::reset() { *this = AdaptiveStepDetector(settings_); }

}  // namespace pedonav::core
