#pragma once

// Shared by the service tests: a simulated walk as a phone posts it, and step-by-step equality.
#include <gtest/gtest.h>

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/simulator.h"
#include "core/step_positioner.h"

namespace pedonav::service {

// One-second batches of the walk as JSON text, accelerometer and gyroscope.
inline std::vector<std::string> one_second_batches(const core::SimulatedWalk& walk) {
  std::vector<std::string> batches;
  const std::int64_t end_ns = walk.accelerometer.back().t_ns + 1;
  for (std::int64_t seq = 0; seq * 1'000'000'000 < end_ns; ++seq) {
    nlohmann::json batch = {{"seq", seq}};
    const auto add = [&](const std::vector<core::Sample>& samples, const char* key) {
      batch[key] = nlohmann::json::array();
      for (const core::Sample& s : samples) {
        if (s.t_ns / 1'000'000'000 == seq) {
          batch[key].push_back({s.t_ns, s.value.x(), s.value.y(), s.value.z()});
        }
      }
    };
    add(walk.accelerometer, "accelerometer");
    add(walk.gyroscope, "gyroscope");
    batches.push_back(batch.dump());
  }
  return batches;
}

inline void expect_same_steps(const std::vector<core::Step>& a, const std::vector<core::Step>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].index, b[i].index);
    EXPECT_EQ(a[i].t_ns, b[i].t_ns);
    EXPECT_EQ(a[i].length_m, b[i].length_m);
    EXPECT_EQ(a[i].heading_rad, b[i].heading_rad);
    EXPECT_EQ(a[i].position_m, b[i].position_m) << "step " << i;
  }
}

}  // namespace pedonav::service
