#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "core/ring_queue.h"
#include "core/sample.h"

namespace pedonav::core {

struct StreamMergerSettings {
  // Sensors whose streams are waited for (bit i = Sensor value i). A sample is released only when
  // every expected sensor has a queued sample at or after it, so unsynchronised streams are
  // processed in time order whichever way a batch interleaves them.
  unsigned expected_sensors = (1u << 0) | (1u << 1);  // accelerometer and gyroscope
  // A sensor that falls silent must not stall the others: a sample older than the newest one seen
  // by more than this is released without waiting.
  double max_hold_s = 5.0;
};

// Merges per-sensor streams, each in time order, into one time-ordered stream. Samples that arrive
// after a later sample has already been released cannot be placed and are dropped (counted in
// state().late). Ties are broken by sensor order, so the output depends only on the sequence of
// samples pushed, never on how it was split into batches.
class StreamMerger {
 public:
  struct State {
    std::uint64_t released = 0;
    std::uint64_t late = 0;  // dropped: older than a sample already released
    std::int64_t last_released_t_ns = 0;
  };

  explicit StreamMerger(const StreamMergerSettings& settings = {});

  void push(const Sample& sample);
  // The next sample in time order that is safe to release, if any.
  std::optional<Sample> pop();
  // After the last push: releases everything still held.
  std::optional<Sample> pop_flush();
  const State& state() const { return state_; }

 private:
  std::optional<Sample> pop_if(bool flushing);

  StreamMergerSettings settings_;
  std::int64_t max_hold_ns_ = 0;
  std::array<RingQueue<Sample>, kSensorCount> queues_;
  std::int64_t newest_t_ns_ = 0;
  bool any_pushed_ = false;
  bool any_released_ = false;
  State state_;
};

// A batch's samples in the order the merger releases them when it holds the whole batch: by time,
// ties by sensor order, each sensor's own order kept. Fed in this order, the merger's hold applies
// between batches and never between the arrays of one: a 10 s batch that lists the gyroscope first
// would otherwise push its gyroscope samples more than max_hold_s past the accelerometer's, and
// those would be released early and the accelerometer's then dropped as late.
std::vector<Sample> time_ordered(std::span<const Sample> samples);

}  // namespace pedonav::core
