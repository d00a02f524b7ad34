#pragma once

// What every importer promises about its output (formats/recording.h), checked on each input the
// fuzzer makes: a broken promise aborts, which libFuzzer reports as a crash with the input.
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "core/sample.h"
#include "formats/recording.h"

namespace pedonav::fuzz {

inline void require(bool ok, const char* what) {
  if (ok) return;
  std::fprintf(stderr, "fuzz check failed: %s\n", what);
  std::abort();
}

// Each sensor's timestamps strictly increasing, values finite.
inline void check_stream(const std::vector<core::Sample>& samples) {
  std::array<bool, core::kSensorCount> seen{};
  std::array<std::int64_t, core::kSensorCount> last_t_ns{};
  for (const core::Sample& sample : samples) {
    const auto sensor = static_cast<std::size_t>(sample.sensor);
    require(sensor < static_cast<std::size_t>(core::kSensorCount), "sensor out of range");
    require(!seen[sensor] || sample.t_ns > last_t_ns[sensor], "t_ns not strictly increasing");
    require(sample.value.allFinite(), "non-finite sample value");
    seen[sensor] = true;
    last_t_ns[sensor] = sample.t_ns;
  }
}

// check_stream, plus all samples and reference positions in time order.
inline void check_recording(const formats::Recording& recording) {
  check_stream(recording.samples);
  for (std::size_t i = 1; i < recording.samples.size(); ++i) {
    require(recording.samples[i - 1].t_ns <= recording.samples[i].t_ns, "samples out of order");
  }
  for (std::size_t i = 1; i < recording.reference.size(); ++i) {
    require(recording.reference[i - 1].t_ns <= recording.reference[i].t_ns,
            "reference positions out of order");
  }
}

}  // namespace pedonav::fuzz
