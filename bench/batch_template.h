#pragma once
// A client's one-second batch of a simulated walk, as JSON text: the load generator and the
// ingest benchmark post the same bodies.

#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "core/simulator.h"

namespace pedonav::bench {

// One second of a simulated walk at the phone's rate, pre-formatted: only timestamps change.
struct BatchTemplate {
  struct Entry {
    std::int64_t offset_ns;
    std::string values;  // ",x,y,z]"
  };
  std::vector<Entry> accel;
  std::vector<Entry> gyro;

  explicit BatchTemplate(double rate_hz) {
    core::WalkScenario scenario = core::corridor_scenario();
    scenario.accel_rate_hz = rate_hz;
    scenario.gyro_rate_hz = rate_hz;
    const core::SimulatedWalk walk = core::simulate_walk(scenario);
    const auto take = [](const std::vector<core::Sample>& samples, std::vector<Entry>& out) {
      const std::int64_t start = 10'000'000'000;  // one second from mid-walk
      for (const core::Sample& s : samples) {
        if (s.t_ns < start || s.t_ns >= start + 1'000'000'000) continue;
        char values[96];
        std::snprintf(values, sizeof values, ",%.6f,%.6f,%.6f]", s.value.x(), s.value.y(),
                      s.value.z());
        out.push_back({s.t_ns - start, values});
      }
    };
    take(walk.accelerometer, accel);
    take(walk.gyroscope, gyro);
  }
  std::size_t samples() const { return accel.size() + gyro.size(); }

  std::string body(std::int64_t seq) const {
    std::string out = "{\"seq\":" + std::to_string(seq) + ",\"accelerometer\":[";
    const std::int64_t base = seq * 1'000'000'000;
    const auto append = [&](const std::vector<Entry>& entries) {
      for (std::size_t i = 0; i < entries.size(); ++i) {
        if (i > 0) out += ',';
        out += '[';
        out += std::to_string(base + entries[i].offset_ns);
        out += entries[i].values;
      }
    };
    append(accel);
    out += "],\"gyroscope\":[";
    append(gyro);
    out += "]}";
    return out;
  }
};

}  // namespace pedonav::bench
