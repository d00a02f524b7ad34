#include "formats/summary_json.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>

#include "core/pipeline.h"
#include "core/simulator.h"

namespace pedonav::formats {
namespace {

core::PipelineSummary walked_summary(bool gyroscope) {
  const core::SimulatedWalk walk = core::simulate_walk(core::square_scenario());
  core::PipelineSettings settings;
  if (!gyroscope) settings.merge.expected_sensors = 1u << 0;  // the accelerometer only
  core::Pipeline pipeline(settings);
  pipeline.add(walk.accelerometer);
  if (gyroscope) pipeline.add(walk.gyroscope);
  pipeline.finish();
  return pipeline.summary();
}

TEST(SummaryJsonTest, AStoredSummaryReadsBackToTheSameDocument) {
  for (const bool gyroscope : {true, false}) {
    const nlohmann::json written = summary_to_json(walked_summary(gyroscope));
    ASSERT_GT(written["steps"].get<int>(), 0);
    ASSERT_EQ(written["heading"].is_null(), !gyroscope);
    EXPECT_EQ(summary_to_json(summary_from_json(written)), written) << "gyroscope " << gyroscope;
    // Through text, as the store keeps it: doubles are written so that they read back exactly.
    EXPECT_EQ(summary_to_json(summary_from_json(nlohmann::json::parse(written.dump()))), written);
  }
}

TEST(SummaryJsonTest, NumbersWrittenAsNullReadBackAsNan) {
  core::PipelineSummary summary = walked_summary(true);
  summary.distance_m = std::numeric_limits<double>::infinity();
  summary.step_heading.mean_rad = std::numeric_limits<double>::quiet_NaN();
  summary.ins.velocity_mps.x() = std::numeric_limits<double>::quiet_NaN();
  const std::string stored = summary_to_json(summary).dump();  // NaN and ∞ as null
  ASSERT_NE(stored.find("\"distance_m\":null"), std::string::npos);
  const core::PipelineSummary read = summary_from_json(nlohmann::json::parse(stored));
  EXPECT_TRUE(std::isnan(read.distance_m));
  EXPECT_TRUE(std::isnan(read.step_heading.mean_rad));
  EXPECT_TRUE(std::isnan(read.ins.velocity_mps.x()));
  EXPECT_EQ(summary_to_json(read).dump(), stored);
}

TEST(SummaryJsonTest, FieldsAnOlderSummaryLacksKeepTheirDefaults) {
  nlohmann::json old = summary_to_json(walked_summary(true));
  old.erase("gaps");
  old.erase("late_samples");
  const core::PipelineSummary read = summary_from_json(old);
  EXPECT_EQ(read.gaps, 0u);
  EXPECT_EQ(read.late_samples, 0u);
  EXPECT_EQ(read.steps, old["steps"].get<std::uint64_t>());
}

}  // namespace
}  // namespace pedonav::formats
