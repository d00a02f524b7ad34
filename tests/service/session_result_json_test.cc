#include "service/session_result_json.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <span>
#include <string>

#include "core/pipeline.h"
#include "core/simulator.h"

namespace pedonav::service {
namespace {

std::string through_nlohmann(const SessionResult& result) { return result_to_json(result).dump(); }

// The summaries of a walk fed one second at a time, as a session's stored result is after each
// batch: no samples yet, one stream, both, the first steps, the end.
TEST(SessionResultJsonTest, TheTextIsNlohmannsDumpAfterEveryBatchOfAWalk) {
  const core::SimulatedWalk walk = core::simulate_walk(core::square_scenario());
  for (const bool gyroscope : {true, false}) {
    core::PipelineSettings settings;
    if (!gyroscope) settings.merge.expected_sensors = 1u << 0;  // the accelerometer only
    core::Pipeline pipeline(settings);
    SessionResult result;
    result.engine = pipeline.summary();
    EXPECT_EQ(result_json_text(result), through_nlohmann(result)) << "before any sample";
    std::size_t gyro_next = 0;
    const std::span<const core::Sample> accel(walk.accelerometer);
    for (std::size_t first = 0; first < accel.size(); first += 100) {
      const std::span<const core::Sample> batch =
          accel.subspan(first, std::min<std::size_t>(100, accel.size() - first));
      pipeline.add(std::vector<core::Sample>(batch.begin(), batch.end()));
      if (gyroscope) {
        std::vector<core::Sample> gyro;
        while (gyro_next < walk.gyroscope.size() &&
               walk.gyroscope[gyro_next].t_ns <= batch.back().t_ns) {
          gyro.push_back(walk.gyroscope[gyro_next++]);
        }
        pipeline.add(gyro);
      }
      result.engine = pipeline.summary();
      ASSERT_EQ(result_json_text(result), through_nlohmann(result)) << "after sample " << first;
    }
    pipeline.finish();
    result.engine = pipeline.summary();
    result.ended = true;
    ASSERT_GT(result.engine.steps, 0u);
    EXPECT_EQ(result.engine.heading_available, gyroscope);
    EXPECT_EQ(result_json_text(result), through_nlohmann(result)) << "ended";
  }
}

TEST(SessionResultJsonTest, EdgeNumbersAndTextAreWrittenAsNlohmannWritesThem) {
  constexpr double kNan = std::numeric_limits<double>::quiet_NaN();
  constexpr double kInf = std::numeric_limits<double>::infinity();
  SessionResult result;
  core::PipelineSummary& engine = result.engine;
  engine.steps = std::numeric_limits<std::uint64_t>::max();
  engine.distance_m = kInf;
  engine.position_m = {-0.0, 1e20, 1e-7};
  engine.duration_s = 3.0;  // an integral double keeps its ".0"
  engine.first_t_ns = std::numeric_limits<std::int64_t>::min();
  engine.last_t_ns = -1;
  engine.heading_available = true;
  engine.heading_rad = -kInf;
  engine.step_heading = {.first_rad = kNan,
                         .last_rad = std::numeric_limits<double>::denorm_min(),
                         .mean_rad = std::numeric_limits<double>::max(),
                         .min_rad = -std::numeric_limits<double>::min(),
                         .max_rad = 0.1};
  engine.ins.position_m = {123456789.125, -0.5, kNan};
  engine.ins.velocity_mps = {1e15, 1e16, 1e17};
  engine.streams[static_cast<std::size_t>(core::Sensor::kMagnetometer)] = {
      .samples = 1, .first_t_ns = 5, .last_t_ns = 5};
  engine.streams[static_cast<std::size_t>(core::Sensor::kAccelerometer)] = {
      .samples = 3, .first_t_ns = 0, .last_t_ns = 2'000'000'000};  // 1 Hz
  engine.late_samples = 7;
  engine.gaps = 2;
  result.missing_seqs = {-3, 0, 4'000'000'000'000};
  result.missing_count = 1'000'000;
  result.warnings = {R"(quote " and backslash \ and a tab	)", "ünïcode", ""};
  const std::string text = result_json_text(result);
  EXPECT_EQ(text, through_nlohmann(result));
  EXPECT_NE(text.find(R"("duration_s":3.0)"), std::string::npos) << text;
  EXPECT_NE(text.find(R"("rate_hz":1.0)"), std::string::npos) << text;
}

}  // namespace
}  // namespace pedonav::service
