#include "core/smoother.h"

#include <algorithm>

#include "core/sample.h"

namespace pedonav::core {
namespace {
constexpr std::size_t kResumInterval = 4096;
}

Smoother::Smoother(const SmootherSettings& settings)
    : settings_(settings),
      window_ns_(settings.window_s > 0.0 ? static_cast<std::int64_t>(settings.window_s * kNsPerS)
                                         : 0) {}

const Eigen::Vector3d& Smoother::update(std::int64_t t_ns, const Eigen::Vector3d& value) {
  if (window_.empty() && !state_.full) first_t_ns_ = t_ns;
  const std::int64_t interval_ns = window_.empty() ? 0 : saturating_sub(t_ns, window_.back().t_ns);
  window_.push_back({t_ns, value});
  sum_ += value;

  const bool by_time = window_ns_ > 0;
  const auto max_samples = static_cast<std::size_t>(std::max(settings_.window_samples, 1));
  while (by_time ? window_.front().t_ns <= saturating_sub(t_ns, window_ns_)
                 : window_.size() > max_samples) {
    sum_ -= window_.front().value;
    window_.pop_front();
  }
  if (++updates_since_resum_ >= kResumInterval) {
    sum_.setZero();
    for (std::size_t i = 0; i < window_.size(); ++i) sum_ += window_[i].value;
    updates_since_resum_ = 0;
  }

  state_.window_count = window_.size();
  // By time, the window is full once the samples seen span it (each covers one interval).
  state_.full = state_.full || (by_time ? saturating_add(saturating_sub(t_ns, first_t_ns_),
                                                         interval_ns) >= window_ns_
                                        : window_.size() == max_samples);
  state_.mean = sum_ / static_cast<double>(window_.size());
  return state_.mean;
}

void Smoother::reset() { *this = Smoother(settings_); }

}  // namespace pedonav::core
