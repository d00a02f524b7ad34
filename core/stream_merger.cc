#include "core/stream_merger.h"

#include <algorithm>

namespace pedonav::core {

StreamMerger::StreamMerger(const StreamMergerSettings& settings)
    : settings_(settings), max_hold_ns_(static_cast<std::int64_t>(settings.max_hold_s * kNsPerS)) {}

void StreamMerger::push(const Sample& sample) {
  if (any_released_ && sample.t_ns < state_.last_released_t_ns) {
    ++state_.late;
    return;
  }
  queues_[static_cast<std::size_t>(sample.sensor)].push_back(sample);
  if (!any_pushed_ || sample.t_ns > newest_t_ns_) newest_t_ns_ = sample.t_ns;
  any_pushed_ = true;
}

std::optional<Sample> StreamMerger::pop() { return pop_if(false); }

std::optional<Sample> StreamMerger::pop_flush() { return pop_if(true); }

std::optional<Sample> StreamMerger::pop_if(bool flushing) {
  std::size_t earliest = kSensorCount;
  bool waiting_for_expected = false;
  for (std::size_t i = 0; i < kSensorCount; ++i) {
    if (queues_[i].empty()) {
      waiting_for_expected = waiting_for_expected || ((settings_.expected_sensors >> i) & 1u) != 0;
      continue;
    }
    if (earliest == kSensorCount || queues_[i].front().t_ns < queues_[earliest].front().t_ns) {
      earliest = i;
    }
  }
  if (earliest == kSensorCount) return std::nullopt;

  const Sample sample = queues_[earliest].front();
  const bool held_too_long = newest_t_ns_ - sample.t_ns > max_hold_ns_;
  if (waiting_for_expected && !flushing && !held_too_long) return std::nullopt;

  queues_[earliest].pop_front();
  ++state_.released;
  state_.last_released_t_ns = sample.t_ns;
  any_released_ = true;
  return sample;
}

std::vector<Sample> time_ordered(std::span<const Sample> samples) {
  const auto earlier = [](const Sample& a, const Sample& b) {
    return a.t_ns != b.t_ns ? a.t_ns < b.t_ns : a.sensor < b.sensor;
  };
  std::vector<Sample> ordered(samples.begin(), samples.end());
  // Stored batches are in order already: a replay only checks.
  if (!std::is_sorted(ordered.begin(), ordered.end(), earlier)) {
    std::stable_sort(ordered.begin(), ordered.end(), earlier);
  }
  return ordered;
}

}  // namespace pedonav::core
