#pragma once

#include <algorithm>
#include <iterator>
#include <vector>

#include "core/simulator.h"

namespace pedonav::core {

// Both sensors of a simulated walk in time order, as a phone delivers them.
inline std::vector<Sample> interleaved(const SimulatedWalk& walk) {
  std::vector<Sample> samples;
  std::merge(walk.accelerometer.begin(), walk.accelerometer.end(), walk.gyroscope.begin(),
             walk.gyroscope.end(), std::back_inserter(samples),
             [](const Sample& a, const Sample& b) { return a.t_ns < b.t_ns; });
  return samples;
}

}  // namespace pedonav::core
