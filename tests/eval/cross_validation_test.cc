#include "eval/cross_validation.h"

#include <gtest/gtest.h>

#include <fstream>
#include <string>

#include "core/simulator.h"
#include "formats/csv_writer.h"
#include "tests/formats/test_files.h"

namespace pedonav::eval {
namespace {

// Three sets of simulated corridor walks (different seeds). Set "long" claims every distance
// 20 % longer than walked, so a step length fitted with it is longer than one fitted without it.
class CrossValidationTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = formats::testing::test_dir();
    std::uint64_t seed = 1;
    for (const char* set : {"a", "b", "long"}) {
      for (int i = 0; i < 2; ++i) add(set, seed++, std::string(set) == "long" ? 1.2 : 1.0);
    }
  }

  void add(const std::string& set, std::uint64_t seed, double distance_factor) {
    core::WalkScenario scenario = core::corridor_scenario();
    scenario.seed = seed;
    const core::SimulatedWalk walk = core::simulate_walk(scenario);
    const std::string name = set + std::to_string(seed);
    std::ofstream accel(dir_ / (name + "-accelerometer.csv"));
    formats::write_csv_stream(accel, walk.accelerometer);
    std::ofstream gyro(dir_ / (name + "-gyroscope.csv"));
    formats::write_csv_stream(gyro, walk.gyroscope);
    ManifestRecording recording;
    recording.id = set + "/" + name;
    recording.set = set;
    recording.request.accelerometer = (dir_ / (name + "-accelerometer.csv")).string();
    recording.request.gyroscope = (dir_ / (name + "-gyroscope.csv")).string();
    recording.truth.steps = walk.truth.step_t_ns.size();
    recording.truth.distance_m = walk.truth.distance_m * distance_factor;
    manifest_.recordings.push_back(recording);
  }

  std::filesystem::path dir_;
  Manifest manifest_;
};

const Fit& fold(const CrossValidation& validation, const std::string& set) {
  for (const Fit& fit : validation.folds) {
    if (fit.held_out_set == set) return fit;
  }
  throw std::runtime_error("no fold for " + set);
}

TEST_F(CrossValidationTest, ScoresEachSetWithConstantsFittedWithoutIt) {
  CrossValidationOptions options;
  options.knobs = {};  // the length model only
  const CrossValidation validation =
      cross_validate(manifest_, core::settings_for(core::Mode::kDefault), options);
  ASSERT_EQ(validation.folds.size(), 3U);
  ASSERT_EQ(validation.results.size(), manifest_.recordings.size());

  const double k_without_long = fold(validation, "long").settings.weinberg_k;
  const double k_without_a = fold(validation, "a").settings.weinberg_k;
  EXPECT_GT(k_without_a, k_without_long * 1.05);  // the fold without "a" learnt from "long"
  EXPECT_GT(validation.all_sets.settings.weinberg_k, k_without_long);
  EXPECT_LT(validation.all_sets.settings.weinberg_k, k_without_a * 1.2);
  EXPECT_EQ(fold(validation, "a").training_distance_recordings, 4U);

  // Each recording is the plain evaluation with its fold's settings, bit for bit.
  for (std::size_t r = 0; r < manifest_.recordings.size(); ++r) {
    const ManifestRecording& recording = manifest_.recordings[r];
    const RecordingResult plain =
        evaluate_recording(recording, fold(validation, recording.set).settings);
    EXPECT_EQ(validation.results[r].id, recording.id);
    EXPECT_EQ(validation.results[r].steps, plain.steps);
    EXPECT_EQ(validation.results[r].distance_m, plain.distance_m);
  }
  // Held out, "long" is scored with the length of the honest sets: about 1/1.2 of its claims.
  for (std::size_t r = 4; r < 6; ++r) {
    EXPECT_NEAR(*validation.results[r].distance_error_pct, (1.0 / 1.2 - 1.0) * 100.0, 3.0);
  }
}

TEST_F(CrossValidationTest, ChoosesTheKnobValueThatCountsTheTrainingSteps) {
  CrossValidationOptions options;
  options.knobs = {
      {"adaptive_steps.min_sigma_mps2",
       {50.0, 0.4},  // 50 m/s² would call every walk still: 0 steps
       [](core::PipelineSettings& s, double v) { s.adaptive_steps.min_sigma_mps2 = v; }}};
  options.length = LengthFamily::kConstant;
  const CrossValidation validation =
      cross_validate(manifest_, core::settings_for(core::Mode::kDefault), options);
  for (const Fit& fit : validation.folds) {
    ASSERT_EQ(fit.knob_values.size(), 1U);
    EXPECT_EQ(fit.knob_values[0], 0.4) << fit.held_out_set;
    EXPECT_EQ(fit.settings.adaptive_steps.min_sigma_mps2, 0.4);
    EXPECT_EQ(fit.settings.step_length_model, core::StepLengthModel::kConstant);
    EXPECT_LT(fit.training_error_pct, 5.0);
    EXPECT_EQ(fit.training_step_recordings, 4U);
  }
  const nlohmann::json json = cross_validation_to_json(validation, options);
  EXPECT_EQ(json["folds"].size(), 3U);
  EXPECT_EQ(json["folds"][2]["held_out_set"], "long");
  EXPECT_EQ(json["all_sets"]["knobs"]["adaptive_steps.min_sigma_mps2"], 0.4);
  EXPECT_EQ(json["all_sets"]["step_length"]["model"], "constant");
  EXPECT_TRUE(json["all_sets"]["held_out_set"].is_null());
}

TEST_F(CrossValidationTest, ReportsARecordingThatFailsToImportAndFitsOnTheRest) {
  manifest_.recordings[0].request.accelerometer = (dir_ / "missing.csv").string();
  CrossValidationOptions options;
  options.knobs = {};
  const CrossValidation validation =
      cross_validate(manifest_, core::settings_for(core::Mode::kDefault), options);
  ASSERT_TRUE(validation.results[0].error.has_value());
  EXPECT_NE(validation.results[0].error->find("missing.csv"), std::string::npos);
  EXPECT_EQ(fold(validation, "b").training_distance_recordings, 3U);
  EXPECT_FALSE(validation.results[1].error.has_value());
}

}  // namespace
}  // namespace pedonav::eval
