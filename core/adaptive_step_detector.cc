#include "core/adaptive_step_detector.h"

#include <algorithm>
#include <cmath>

#include "core/sample.h"

namespace pedonav::core {

AdaptiveStepDetector::AdaptiveStepDetector(const AdaptiveStepDetectorSettings& settings)
    : settings_(settings),
      confirm_steps_(std::clamp(settings.confirm_steps, 1, kMaxConfirmSteps)),
      weak_confirm_steps_(std::clamp(settings.weak_confirm_steps, 1, kMaxConfirmSteps)),
      min_interval_ns_(static_cast<std::int64_t>(settings.min_interval_s * kNsPerS)),
      max_interval_ns_(static_cast<std::int64_t>(settings.max_interval_s * kNsPerS)),
      window_ns_(settings.window_s * kNsPerS) {}

int AdaptiveStepDetector::update(std::int64_t t_ns, double magnitude_mps2, double heading_rad) {
  if (!has_last_) {
    has_last_ = true;
    last_t_ns_ = t_ns;
    state_.mean_mps2 = magnitude_mps2;
    trough_ = magnitude_mps2;
    return 0;
  }
  const double dt_ns =
      static_cast<double>(std::max<std::int64_t>(saturating_sub(t_ns, last_t_ns_), 0));
  const double alpha = dt_ns / (window_ns_ + dt_ns);
  const double deviation = magnitude_mps2 - state_.mean_mps2;
  const double mean = state_.mean_mps2 + alpha * deviation;
  const double variance = variance_ + alpha * (deviation * deviation - variance_);
  last_t_ns_ = t_ns;
  state_.mean_mps2 = mean;
  variance_ = variance;
  state_.sigma_mps2 = std::sqrt(variance);
  trough_ = std::min(trough_, magnitude_mps2);

  if (!armed_) {
    if (state_.sigma_mps2 >= settings_.min_sigma_mps2 &&
        magnitude_mps2 > mean + settings_.k_sigma * state_.sigma_mps2) {
      armed_ = true;
      weak_ = state_.sigma_mps2 < settings_.weak_sigma_mps2;
      peak_ = std::max(peak_, magnitude_mps2);
    }
    return 0;
  }
  peak_ = std::max(peak_, magnitude_mps2);
  if (magnitude_mps2 >= mean - settings_.release_sigma * state_.sigma_mps2) return 0;
  armed_ = false;
  return on_candidate(t_ns, magnitude_mps2, heading_rad);
}

int AdaptiveStepDetector::on_candidate(std::int64_t t_ns, double magnitude_mps2,
                                       double heading_rad) {
  const bool has_previous = state_.walking || pending_count_ > 0;
  const std::int64_t previous_t_ns =
      state_.walking
          ? state_.last_step_t_ns
          : (pending_count_ > 0 ? pending_[static_cast<std::size_t>(pending_count_ - 1)].t_ns : 0);
  const std::int64_t interval_ns = has_previous ? saturating_sub(t_ns, previous_t_ns) : 0;
  if (has_previous) {
    double min_interval_ns = static_cast<double>(min_interval_ns_);
    if (state_.walking) {
      min_interval_ns =
          std::max(min_interval_ns, settings_.min_interval_fraction * recent_interval_ns_);
    }
    if (static_cast<double>(interval_ns) < min_interval_ns) {
      // During a walk, a second bump of the step: its peak and trough stay the step's. Before
      // one, a cycle faster than anyone steps: the pending candidates were not a walk's start.
      ++state_.rejected;
      if (!state_.walking && interval_ns < min_interval_ns_) {
        state_.rejected += static_cast<std::uint64_t>(pending_count_);
        pending_count_ = 0;
      }
      return 0;
    }
  }
  const bool continues = has_previous && interval_ns <= max_interval_ns_;
  DetectedStep candidate{.t_ns = t_ns,
                         .peak_mps2 = peak_,
                         .trough_mps2 = trough_,
                         .interval_s = continues ? ns_to_s(interval_ns) : 0.0,
                         .heading_rad = heading_rad};
  peak_ = 0.0;
  trough_ = magnitude_mps2;

  if (state_.walking) {
    // A walk goes on at its rhythm: a weak candidate off the beat ends it, and so do
    // off_beat_steps strong ones in a row (a change of pace takes one or two).
    const double ratio = static_cast<double>(interval_ns) / recent_interval_ns_;
    const bool on_beat = ratio <= settings_.regularity && ratio * settings_.regularity >= 1.0;
    off_beat_run_ = on_beat ? 0 : off_beat_run_ + 1;
    const bool rhythm_lost =
        settings_.off_beat_steps > 0 && off_beat_run_ >= settings_.off_beat_steps;
    if (continues && (on_beat || (!weak_ && !rhythm_lost))) {
      recent_interval_ns_ += 0.25 * (static_cast<double>(interval_ns) - recent_interval_ns_);
      completed_[0] = candidate;
      ++state_.steps;
      state_.last_step_t_ns = t_ns;
      return 1;
    }
    state_.walking = false;  // the walk stopped; this may start the next one
  }
  if (!continues) {
    state_.rejected += static_cast<std::uint64_t>(pending_count_);
    pending_count_ = 0;
  }
  pending_[static_cast<std::size_t>(pending_count_)] = candidate;
  pending_weak_[static_cast<std::size_t>(pending_count_)] = weak_;
  ++pending_count_;
  // Keep the latest candidates that keep a rhythm; the older ones were not a walk's start.
  while (pending_count_ >= 3 && !pending_is_rhythmic()) {
    std::copy(pending_.begin() + 1, pending_.begin() + pending_count_, pending_.begin());
    std::copy(pending_weak_.begin() + 1, pending_weak_.begin() + pending_count_,
              pending_weak_.begin());
    --pending_count_;
    ++state_.rejected;
  }
  const bool weak = std::any_of(pending_weak_.begin(), pending_weak_.begin() + pending_count_,
                                [](bool w) { return w; });
  return pending_count_ >= (weak ? weak_confirm_steps_ : confirm_steps_) ? emit_pending() : 0;
}

bool AdaptiveStepDetector::pending_is_rhythmic() const {
  // The intervals between pending candidates, each within `regularity` of their median (so a
  // pocket's alternating short and long steps keep a rhythm, a knock now and then does not).
  std::array<double, kMaxConfirmSteps> intervals{};
  const int n = pending_count_ - 1;
  for (int i = 0; i < n; ++i) {
    intervals[static_cast<std::size_t>(i)] = pending_[static_cast<std::size_t>(i + 1)].interval_s;
  }
  std::nth_element(intervals.begin(), intervals.begin() + n / 2, intervals.begin() + n);
  const double median_s = intervals[static_cast<std::size_t>(n / 2)];
  for (int i = 1; i < pending_count_; ++i) {
    const double ratio = pending_[static_cast<std::size_t>(i)].interval_s / median_s;
    if (!(ratio <= settings_.regularity && ratio * settings_.regularity >= 1.0)) return false;
  }
  return true;
}

int AdaptiveStepDetector::emit_pending() {
  const int count = pending_count_;
  // The first step's own interval is unknown: it takes the one to the second.
  if (count >= 2) pending_[0].interval_s = pending_[1].interval_s;
  double interval_sum_s = 0.0;
  for (int i = 0; i < count; ++i) {
    completed_[static_cast<std::size_t>(i)] = pending_[static_cast<std::size_t>(i)];
    if (i > 0) interval_sum_s += pending_[static_cast<std::size_t>(i)].interval_s;
  }
  recent_interval_ns_ = count >= 2 ? interval_sum_s / (count - 1) * kNsPerS : 0.0;
  state_.walking = true;
  off_beat_run_ = 0;
  state_.steps += static_cast<std::uint64_t>(count);
  state_.last_step_t_ns = pending_[static_cast<std::size_t>(count - 1)].t_ns;
  pending_count_ = 0;
  return count;
}

void AdaptiveStepDetector::reset() { *this = AdaptiveStepDetector(settings_); }

}  // namespace pedonav::core
