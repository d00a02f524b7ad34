#pragma once

#include <array>
#include <cstdint>
#include <span>

#include "core/sample.h"

// Where a batch's samples may lie in time among a session's other batches, checked before anything
// is stored: each sensor's timestamps increase in seq order (a batch that fills a gap fits between
// its neighbours), and no batch jumps ahead of the session by more than a bound (a phone's clock
// stepping forward would otherwise leave every later batch "earlier than the last accepted").
// Each check throws ServiceError (unprocessable) with the JSON pointer of the offending sample.
namespace pedonav::service {

// Per sensor, the first and last sample time of some batches.
struct SensorSpans {
  std::array<bool, core::kSensorCount> has{};
  std::array<std::int64_t, core::kSensorCount> first_t_ns{};
  std::array<std::int64_t, core::kSensorCount> last_t_ns{};
  std::array<std::size_t, core::kSensorCount> count{};

  // Widens the spans by these samples (any order).
  void add(std::span<const core::Sample> samples);
  void add(const SensorSpans& other);
  bool any() const { return has[0] || has[1] || has[2]; }
  std::int64_t latest_t_ns() const;  // any()
};

// Refuses two samples in a row (in time order) more than max_jump_ns apart.
void check_no_jump_within(std::span<const core::Sample> ordered, std::int64_t max_jump_ns);

// A batch after every accepted one: each sensor starts at or after its last accepted sample, and
// the batch starts at most max_jump_ns after the session's latest sample.
void check_follows(const SensorSpans& accepted, const SensorSpans& batch, std::int64_t max_jump_ns);

// A batch filling a gap at `seq`: each sensor starts at or after its last sample in the batches
// before seq, and ends at or before its first sample in the batches after.
void check_fits_between(const SensorSpans& before, const SensorSpans& batch,
                        const SensorSpans& after, std::int64_t seq);

}  // namespace pedonav::service
