#include "formats/track_json.h"

#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <vector>

namespace pedonav::formats {
namespace {

TEST(TrackJsonTest, WrittenTextReadsBackAsTheDocumentWithNanAsNull) {
  core::TrackPoint point;
  point.t_ns = 9'000'000'000'123;
  point.heading_rad = 0.1;
  point.position_m = {1.0 / 3.0, -2.5e-7};
  point.ins_position_m = {1e300, 0.0, -0.0};
  point.ins_velocity_mps = {std::nan(""), 1.0, 2.0};
  point.accel_magnitude_mps2 = 9.80665;
  const std::vector<core::TrackPoint> points = {point, core::TrackPoint{}};
  const nlohmann::json written = nlohmann::json::parse(track_page_json("s\"1", 42, true, points));
  nlohmann::json expected_points = nlohmann::json::array();
  for (const core::TrackPoint& p : points) {
    const auto number = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nullptr; };
    expected_points.push_back(
        {{"t_ns", p.t_ns},
         {"heading_rad", number(p.heading_rad)},
         {"position_m", {{"x", number(p.position_m.x())}, {"y", number(p.position_m.y())}}},
         {"ins_position_m",
          {{"x", number(p.ins_position_m.x())},
           {"y", number(p.ins_position_m.y())},
           {"z", number(p.ins_position_m.z())}}},
         {"ins_velocity_mps",
          {{"x", number(p.ins_velocity_mps.x())},
           {"y", number(p.ins_velocity_mps.y())},
           {"z", number(p.ins_velocity_mps.z())}}},
         {"accel_magnitude_mps2", number(p.accel_magnitude_mps2)}});
  }
  const nlohmann::json expected = {
      {"session_id", "s\"1"}, {"next_since_t_ns", 42}, {"more", true}, {"points", expected_points}};
  EXPECT_EQ(written, expected);
  EXPECT_EQ(written["points"][0]["position_m"]["x"].get<double>(), 1.0 / 3.0);  // round trip
}

// The text the trajectory writer produces reads back as the document nlohmann would have built.
TEST(TrackJsonTest, TrajectoryPageReadsBackAsTheDocument) {
  core::Step step;
  step.index = 7;
  step.t_ns = -5;
  step.position_m = {1.0 / 3.0, -0.0};
  step.heading_rad = 1e-300;
  core::Step other;
  other.index = UINT64_MAX / 2;
  other.position_m = {std::nan(""), 2.0};
  const std::vector<core::Step> steps = {step, other};
  const nlohmann::json written =
      nlohmann::json::parse(trajectory_page_json("s\\1", 3, 9, false, steps));
  nlohmann::json points = nlohmann::json::array();
  for (const core::Step& s : steps) {
    const auto number = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nullptr; };
    points.push_back(
        {{"index", s.index},
         {"t_ns", s.t_ns},
         {"position_m", {{"x", number(s.position_m.x())}, {"y", number(s.position_m.y())}}},
         {"heading_rad", number(s.heading_rad)}});
  }
  const nlohmann::json expected = {
      {"session_id", "s\\1"}, {"frame", "local"}, {"origin_m", {{"x", 0.0}, {"y", 0.0}}},
      {"since", 3},           {"next_since", 9},  {"more", false},
      {"points", points}};
  EXPECT_EQ(written, expected);
  EXPECT_EQ(written["points"][0]["position_m"]["x"].get<double>(), 1.0 / 3.0);
}

// Points written as steps arrive give every range the text a page written at once would hold.
TEST(TrackJsonTest, PointsTextExtendedStepByStepGivesTheSamePages) {
  std::vector<core::Step> steps;
  TrajectoryPointsText growing;
  for (std::uint64_t i = 0; i < 9; ++i) {
    core::Step step;
    step.index = i;
    step.t_ns = static_cast<std::int64_t>(i) * 555'000'001;
    step.position_m = {0.1 * static_cast<double>(i), -1.0 / static_cast<double>(i + 3)};
    step.heading_rad = 0.25 * static_cast<double>(i);
    steps.push_back(step);
    growing.extend(steps);
  }
  ASSERT_EQ(growing.size(), steps.size());
  for (std::size_t first = 0; first <= steps.size(); ++first) {
    for (std::size_t count = 0; first + count <= steps.size(); ++count) {
      const std::vector<core::Step> page(
          steps.begin() + static_cast<std::ptrdiff_t>(first),
          steps.begin() + static_cast<std::ptrdiff_t>(first + count));
      EXPECT_EQ(trajectory_page_json("s", 1, 2, true, growing.range(first, count)),
                trajectory_page_json("s", 1, 2, true, page))
          << first << "+" << count;
    }
  }
  growing.clear();
  EXPECT_EQ(growing.size(), 0u);
  EXPECT_EQ(growing.range(0, 0), "");
}

}  // namespace
}  // namespace pedonav::formats
