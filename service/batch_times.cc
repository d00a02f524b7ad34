#include "service/batch_times.h"

#include <algorithm>
#include <string>

#include "service/service_error.h"

namespace pedonav::service {
namespace {

std::string name_of(std::size_t sensor) {
  return std::string(core::sensor_name(static_cast<core::Sensor>(sensor)));
}

std::string seconds(std::int64_t t_ns) { return std::to_string(core::ns_to_s(t_ns)) + " s"; }

}  // namespace

void SensorSpans::add(std::span<const core::Sample> samples) {
  for (const core::Sample& sample : samples) {
    const auto sensor = static_cast<std::size_t>(sample.sensor);
    first_t_ns[sensor] = has[sensor] ? std::min(first_t_ns[sensor], sample.t_ns) : sample.t_ns;
    last_t_ns[sensor] = has[sensor] ? std::max(last_t_ns[sensor], sample.t_ns) : sample.t_ns;
    has[sensor] = true;
    ++count[sensor];
  }
}

void SensorSpans::add(const SensorSpans& other) {
  for (std::size_t sensor = 0; sensor < core::kSensorCount; ++sensor) {
    if (!other.has[sensor]) continue;
    first_t_ns[sensor] = has[sensor] ? std::min(first_t_ns[sensor], other.first_t_ns[sensor])
                                     : other.first_t_ns[sensor];
    last_t_ns[sensor] = has[sensor] ? std::max(last_t_ns[sensor], other.last_t_ns[sensor])
                                    : other.last_t_ns[sensor];
    has[sensor] = true;
    count[sensor] += other.count[sensor];
  }
}

std::int64_t SensorSpans::latest_t_ns() const {
  std::int64_t latest = INT64_MIN;
  for (std::size_t sensor = 0; sensor < core::kSensorCount; ++sensor) {
    if (has[sensor]) latest = std::max(latest, last_t_ns[sensor]);
  }
  return latest;
}

void check_no_jump_within(std::span<const core::Sample> ordered, std::int64_t max_jump_ns) {
  std::array<std::size_t, core::kSensorCount> index{};  // of each sample in its sensor's array
  for (std::size_t i = 0; i < ordered.size(); ++i) {
    const auto sensor = static_cast<std::size_t>(ordered[i].sensor);
    if (i > 0 && core::saturating_sub(ordered[i].t_ns, ordered[i - 1].t_ns) > max_jump_ns) {
      throw unprocessable("timestamp " + std::to_string(ordered[i].t_ns) + " comes " +
                              seconds(core::saturating_sub(ordered[i].t_ns, ordered[i - 1].t_ns)) +
                              " after the batch's previous sample, more than the clock jump "
                              "allowed (" +
                              seconds(max_jump_ns) + ", --max-time-jump)",
                          "/" + name_of(sensor) + "/" + std::to_string(index[sensor]) + "/0");
    }
    ++index[sensor];
  }
}

void check_follows(const SensorSpans& accepted, const SensorSpans& batch,
                   std::int64_t max_jump_ns) {
  if (!accepted.any()) return;
  for (std::size_t sensor = 0; sensor < core::kSensorCount; ++sensor) {
    if (!batch.has[sensor] || !accepted.has[sensor]) continue;
    if (batch.first_t_ns[sensor] < accepted.last_t_ns[sensor]) {
      throw unprocessable("timestamp " + std::to_string(batch.first_t_ns[sensor]) +
                              " is earlier than the last accepted " + name_of(sensor) +
                              " sample (" + std::to_string(accepted.last_t_ns[sensor]) + ")",
                          "/" + name_of(sensor) + "/0/0");
    }
  }
  const std::int64_t latest = accepted.latest_t_ns();
  for (std::size_t sensor = 0; sensor < core::kSensorCount; ++sensor) {
    if (!batch.has[sensor]) continue;
    const std::int64_t jump_ns = core::saturating_sub(batch.first_t_ns[sensor], latest);
    if (jump_ns > max_jump_ns) {
      throw unprocessable(
          "timestamp " + std::to_string(batch.first_t_ns[sensor]) + " is " + seconds(jump_ns) +
              " after the session's latest sample, more than the clock jump "
              "allowed (" +
              seconds(max_jump_ns) + ", --max-time-jump); a new recording needs a new session",
          "/" + name_of(sensor) + "/0/0");
    }
  }
}

void check_fits_between(const SensorSpans& before, const SensorSpans& batch,
                        const SensorSpans& after, std::int64_t seq) {
  for (std::size_t sensor = 0; sensor < core::kSensorCount; ++sensor) {
    if (!batch.has[sensor]) continue;
    if (before.has[sensor] && batch.first_t_ns[sensor] < before.last_t_ns[sensor]) {
      throw unprocessable("seq " + std::to_string(seq) + " fills a gap, but its " +
                              name_of(sensor) + " samples start at " +
                              std::to_string(batch.first_t_ns[sensor]) +
                              ", before the last one of the batches before it (" +
                              std::to_string(before.last_t_ns[sensor]) + ")",
                          "/" + name_of(sensor) + "/0/0");
    }
    if (after.has[sensor] && batch.last_t_ns[sensor] > after.first_t_ns[sensor]) {
      throw unprocessable(
          "seq " + std::to_string(seq) + " fills a gap, but its " + name_of(sensor) +
              " samples end at " + std::to_string(batch.last_t_ns[sensor]) +
              ", after the first one of the batches after it (" +
              std::to_string(after.first_t_ns[sensor]) + ")",
          "/" + name_of(sensor) + "/" + std::to_string(batch.count[sensor] - 1) + "/0");
    }
  }
}

}  // namespace pedonav::service
