#include "eval/eval_report.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <fstream>
#include <numbers>
#include <string>

#include "core/simulator.h"
#include "formats/csv_writer.h"
#include "tests/formats/test_files.h"

namespace pedonav::eval {
namespace {

using formats::testing::contains;

constexpr std::int64_t kEpochMs = 1'574'570'929'000;

// The paper's corridor, simulated, as a two-file CSV recording and as an ILC path file whose
// waypoints (every 22 steps, in a map frame turned by 30°) lie on the true walk.
class EvalReportTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = formats::testing::test_dir();
    walk_ = core::simulate_walk(core::corridor_scenario());
    std::ofstream accel(dir_ / "accelerometer.csv");
    formats::write_csv_stream(accel, walk_.accelerometer);
    std::ofstream gyro(dir_ / "gyroscope.csv");
    formats::write_csv_stream(gyro, walk_.gyroscope);

    std::vector<std::pair<std::int64_t, std::string>> lines;
    const auto add = [&lines](const core::Sample& s, const char* type) {
      const std::int64_t t_ms = kEpochMs + (s.t_ns + 500'000) / 1'000'000;
      char line[200];
      std::snprintf(line, sizeof line, "%lld\t%s\t%.6f\t%.6f\t%.6f\t3\n",
                    static_cast<long long>(t_ms), type, s.value.x(), s.value.y(), s.value.z());
      lines.push_back({t_ms, line});
    };
    for (const core::Sample& s : walk_.accelerometer) add(s, "TYPE_ACCELEROMETER");
    for (const core::Sample& s : walk_.gyroscope) add(s, "TYPE_GYROSCOPE");
    const Eigen::Rotation2Dd map_from_walk(std::numbers::pi / 6.0);
    for (int k = 22; k <= 88; k += 22) {
      const std::int64_t t_ms =
          kEpochMs + walk_.truth.step_t_ns[static_cast<std::size_t>(k - 1)] / 1'000'000;
      const Eigen::Vector2d p =
          Eigen::Vector2d(190.0, 196.0) + map_from_walk * (walk_.truth.final_position_m * k / 88.0);
      char line[200];
      std::snprintf(line, sizeof line, "%lld\tTYPE_WAYPOINT\t%.5f\t%.5f\n",
                    static_cast<long long>(t_ms), p.x(), p.y());
      lines.push_back({t_ms, line});
    }
    std::stable_sort(lines.begin(), lines.end(),
                     [](const auto& a, const auto& b) { return a.first < b.first; });
    std::string text = "#\tstartTime:1574570929000\n";
    for (const auto& [t, line] : lines) text += line;
    formats::testing::write_file(dir_ / "path.txt", text);
  }

  ManifestRecording csv_recording() const {
    ManifestRecording recording;
    recording.id = "sim/corridor";
    recording.set = "sim";
    recording.placement = "hand";
    recording.request.accelerometer = (dir_ / "accelerometer.csv").string();
    recording.request.gyroscope = (dir_ / "gyroscope.csv").string();
    recording.truth.steps = 88;
    recording.truth.distance_m = 66.0;
    return recording;
  }

  ManifestRecording ilc_recording() const {
    ManifestRecording recording;
    recording.id = "ilc/corridor";
    recording.set = "ilc";
    recording.placement = "flat";
    recording.request.format = formats::Format::kIlc;
    recording.request.input = (dir_ / "path.txt").string();
    recording.truth.distance_m = 66.0 * 66.0 / 88.0;  // from the first waypoint (step 22)
    return recording;
  }

  std::filesystem::path dir_;
  core::SimulatedWalk walk_;
};

// The simulated walker strides 0.75 m; evaluating with that known length makes every figure exact.
core::PipelineSettings walker_settings() {
  core::PipelineSettings settings = core::settings_for(core::Mode::kDefault);
  core::set_constant_step_length(settings, 0.75);
  return settings;
}

TEST_F(EvalReportTest, ComparesStepsAndDistanceWithTheTruth) {
  const RecordingResult result = evaluate_recording(csv_recording(), walker_settings());
  ASSERT_FALSE(result.error.has_value()) << *result.error;
  EXPECT_NEAR(static_cast<double>(result.steps), 88.0, 1.0);
  EXPECT_NEAR(*result.steps_error_pct, (static_cast<double>(result.steps) - 88.0) / 88.0 * 100.0,
              1e-9);
  EXPECT_NEAR(result.distance_m, 0.75 * static_cast<double>(result.steps), 1e-9);
  EXPECT_EQ(result.span_basis, "whole recording");
  EXPECT_TRUE(result.heading_available);
  EXPECT_FALSE(result.reference.has_value());
}

TEST_F(EvalReportTest, MeasuresReferenceErrorsBetweenTheFirstAndLastWaypoint) {
  const RecordingResult result = evaluate_recording(ilc_recording(), walker_settings());
  ASSERT_FALSE(result.error.has_value()) << *result.error;
  EXPECT_EQ(result.span_basis, "first to last reference position");
  EXPECT_NEAR(static_cast<double>(result.steps), 67.0, 2.0);  // steps 22 to 88
  ASSERT_TRUE(result.reference.has_value());
  EXPECT_EQ(result.reference->errors_m.size(), 4U);
  EXPECT_LT(result.reference->max_m, 1.5);
  EXPECT_NEAR(*result.reference_error_pct_of_distance,
              result.reference->mean_m / result.reference_distance_m * 100.0, 1e-9);
}

TEST_F(EvalReportTest, ScoresTheManifestsReferencePositionsOfACsvRecording) {
  // The true walk at steps 22, 44, 66 and 88, on the csv clock, in a frame turned by 90°.
  ManifestRecording recording = csv_recording();
  const Eigen::Rotation2Dd frame_from_walk(std::numbers::pi / 2.0);
  for (int k = 22; k <= 88; k += 22) {
    formats::ReferencePosition position;
    position.t_ns = walk_.truth.step_t_ns[static_cast<std::size_t>(k - 1)];
    position.position_m = frame_from_walk * (walk_.truth.final_position_m * k / 88.0);
    recording.truth.reference_positions.push_back(position);
  }
  recording.truth.distance_m.reset();
  const RecordingResult result = evaluate_recording(recording, walker_settings());
  ASSERT_FALSE(result.error.has_value()) << *result.error;
  EXPECT_EQ(result.span_basis, "first to last reference position");
  ASSERT_TRUE(result.reference.has_value());
  EXPECT_EQ(result.reference->errors_m.size(), 4U);
  EXPECT_LT(result.reference->max_m, 1.5);
  EXPECT_NEAR(result.reference_distance_m, walk_.truth.final_position_m.norm() * 66.0 / 88.0, 1e-6);

  recording.truth.reference_points = 5;
  EXPECT_TRUE(contains(evaluate_recording(recording, walker_settings()).notes.at(0),
                       "the manifest expects 5 reference positions; there are 4"));
}

TEST_F(EvalReportTest, ReportsAFailedImportWithItsError) {
  ManifestRecording broken = csv_recording();
  broken.id = "sim/missing";
  broken.request.accelerometer = (dir_ / "missing.csv").string();
  const RecordingResult result = evaluate_recording(broken, core::settings_for(core::Mode::kPaper));
  ASSERT_TRUE(result.error.has_value());
  EXPECT_TRUE(contains(*result.error, "missing.csv: cannot open"));
}

TEST_F(EvalReportTest, SummarisesAndWritesTheDesignedJsonAndMarkdown) {
  const core::PipelineSettings settings = core::settings_for(core::Mode::kDefault);
  ManifestRecording broken = csv_recording();
  broken.id = "sim/missing";
  broken.request.accelerometer = (dir_ / "missing.csv").string();
  const std::vector<RecordingResult> results = {evaluate_recording(csv_recording(), settings),
                                                evaluate_recording(ilc_recording(), settings),
                                                evaluate_recording(broken, settings)};
  const nlohmann::json json = eval_to_json(results, "default", "manifest.json", 1.5);
  const nlohmann::json& summary = json["summary"];
  EXPECT_EQ(summary["recordings"], 3);
  EXPECT_EQ(summary["failed"], 1);
  EXPECT_EQ(summary["steps_abs_error_pct"]["n"], 1);
  EXPECT_EQ(summary["distance_abs_error_pct"]["n"], 2);
  EXPECT_EQ(summary["reference_error_pct_of_distance"]["n"], 1);
  for (const char* key : {"median", "p90", "max"}) {
    EXPECT_TRUE(summary["distance_abs_error_pct"][key].is_number()) << key;
  }
  EXPECT_EQ(json["summary_by_set"]["sim"]["recordings"], 2);
  EXPECT_EQ(json["summary_by_set"]["ilc"]["steps_abs_error_pct"]["median"], nullptr);
  EXPECT_EQ(json["summary_by_placement"]["flat"]["recordings"], 1);
  const nlohmann::json& csv = json["recordings"][0];
  for (const char* key : {"id", "steps", "distance_m", "truth_steps", "truth_distance_m",
                          "steps_error_pct", "distance_error_pct", "reference_error_m"}) {
    EXPECT_TRUE(csv.contains(key)) << key;
  }
  EXPECT_EQ(csv["reference_error_m"], nullptr);
  EXPECT_TRUE(json["recordings"][1]["reference_error_m"].is_number());
  EXPECT_EQ(json["recordings"][2]["status"], "failed");
  EXPECT_TRUE(contains(json["recordings"][2]["error"].get<std::string>(), "missing.csv"));

  const std::string markdown = eval_to_markdown(results, "default", "manifest.json");
  EXPECT_TRUE(contains(markdown, "| set | recordings | failed |"));
  EXPECT_TRUE(contains(markdown, "| sim | 2 | 1 |"));
  EXPECT_TRUE(contains(markdown, "| **all** | 3 | 1 |"));
  EXPECT_TRUE(contains(markdown, "| sim/missing | hand | failed: "));
}

}  // namespace
}  // namespace pedonav::eval
