// Runs the real `pedonav` binary as a user or script would and checks what it prints.
#include <gtest/gtest.h>
#include <unistd.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "tests/cli/run_pedonav.h"

namespace {

namespace fs = std::filesystem;

using pedonav::testing::RunResult;

class CliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           ("pedonav_cli_" + std::string(info->name()) + "_" + std::to_string(getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  RunResult run(const std::string& args) const { return pedonav::testing::run_pedonav(args, dir_); }

  std::string write(const std::string& name, const std::string& content) const {
    const fs::path path = dir_ / name;
    std::ofstream(path) << content;
    return path.string();
  }

  // Simulates the corridor once per test into dir_/corridor.
  std::string corridor(const std::string& extra = "") const {
    const fs::path out = dir_ / "corridor";
    EXPECT_EQ(run("simulate --scenario corridor --out " + out.string()).exit_code, 0);
    return "--accelerometer " + (out / "accelerometer.csv").string() + " --gyroscope " +
           (out / "gyroscope.csv").string() + " " + extra;
  }

  nlohmann::json process_json(const std::string& args) const {
    const RunResult result = run("process --json " + args);
    EXPECT_EQ(result.exit_code, 0) << result.err;
    return nlohmann::json::parse(result.out);
  }

  fs::path dir_;
};

double distance_to(const nlohmann::json& position, double x, double y) {
  return std::hypot(position["x"].get<double>() - x, position["y"].get<double>() - y);
}

TEST_F(CliTest, CorridorScenarioReproducesThePapersStepResult) {
  // The paper's d = 0.75 m, found by walking a known distance (the simulated walker's stride).
  const nlohmann::json summary = process_json(corridor("--preset saleh2012 --step-length 0.75"));
  EXPECT_EQ(summary["step_length_model"], "constant");
  EXPECT_NEAR(summary["steps"].get<double>(), 88.0, 1.0);
  EXPECT_NEAR(summary["distance_m"].get<double>(), 66.0, 0.02 * 66.0);
  EXPECT_LT(distance_to(summary["position_m"], 0.0, 66.0), 2.0);
  EXPECT_NEAR(summary["duration_s"].get<double>(), 51.7, 0.1);

  // Without a known length the default mode's Weinberg model estimates each step's.
  const nlohmann::json estimated = process_json(corridor("--preset saleh2012"));
  EXPECT_EQ(estimated["step_length_model"], "weinberg");
  EXPECT_TRUE(estimated["weinberg_k"].is_number());
  EXPECT_EQ(estimated["steps"], summary["steps"]);
}

// Without a magnetometer stream --magnetic-heading changes nothing, and says so.
TEST_F(CliTest, MagneticHeadingWithoutAMagnetometerSaysSoAndChangesNothing) {
  const nlohmann::json plain = process_json(corridor("--preset saleh2012"));
  const RunResult magnetic =
      run("process --json " + corridor("--preset saleh2012 --magnetic-heading 30"));
  ASSERT_EQ(magnetic.exit_code, 0) << magnetic.err;
  EXPECT_NE(magnetic.err.find("no magnetometer"), std::string::npos) << magnetic.err;
  const nlohmann::json summary = nlohmann::json::parse(magnetic.out);
  EXPECT_EQ(summary["position_m"], plain["position_m"]);
  EXPECT_EQ(summary["heading"], plain["heading"]);
}

// The folder `simulate --out` writes is a recording `process --input` reads, detected or named.
TEST_F(CliTest, TheFolderSimulateWritesIsAnInput) {
  const nlohmann::json files = process_json(corridor("--preset saleh2012"));
  const std::string folder = (dir_ / "corridor").string();
  const nlohmann::json detected = process_json("--input " + folder + " --preset saleh2012");
  const nlohmann::json named =
      process_json("--input " + folder + " --format csv --preset saleh2012");
  EXPECT_EQ(detected["steps"], files["steps"]);
  EXPECT_EQ(detected["distance_m"], files["distance_m"]);
  EXPECT_EQ(named["position_m"], files["position_m"]);
  EXPECT_TRUE(detected["heading"].is_object());  // the gyroscope was read too
}

// --skip-lines is the accelerometer file's; the gyroscope file has its own.
TEST_F(CliTest, SkipLinesCountsForTheAccelerometerFileOnly) {
  const fs::path out = dir_ / "corridor";
  ASSERT_EQ(run("simulate --scenario corridor --out " + out.string()).exit_code, 0);
  const std::string accel = pedonav::testing::read_text(out / "accelerometer.csv");
  const std::string gyro = pedonav::testing::read_text(out / "gyroscope.csv");
  const std::string with_preamble = write("accel.csv", "recorded by a test\nsecond line\n" + accel);
  const std::string gyro_preamble = write("gyro.csv", "one line of preamble\n" + gyro);
  const nlohmann::json plain = process_json(corridor());
  const nlohmann::json skipped = process_json("--accelerometer " + with_preamble + " --gyroscope " +
                                              (out / "gyroscope.csv").string() + " --skip-lines 2");
  EXPECT_EQ(skipped["steps"], plain["steps"]);
  EXPECT_EQ(skipped["position_m"], plain["position_m"]);
  const nlohmann::json both =
      process_json("--accelerometer " + with_preamble + " --gyroscope " + gyro_preamble +
                   " --skip-lines 2 --gyroscope-skip-lines 1");
  EXPECT_EQ(both["position_m"], plain["position_m"]);
}

TEST_F(CliTest, PaperModeInsDivergesAsThePaperFound) {
  const nlohmann::json paper = process_json(corridor("--preset saleh2012 --mode paper"));
  const nlohmann::json& ins = paper["ins"]["position_m"];
  std::printf("paper mode INS end: x %.1f y %.1f z %.1f m (paper: 42.7, 3332.2, -475.2)\n",
              ins["x"].get<double>(), ins["y"].get<double>(), ins["z"].get<double>());
  EXPECT_GT(paper["ins"]["distance_from_start_m"].get<double>(), 10.0 * 66.0);
  EXPECT_NEAR(paper["steps"].get<double>(), 88.0, 1.0);
  // The default mode levels the phone from gravity first and so drifts far less.
  const nlohmann::json fixed = process_json(corridor("--preset saleh2012"));
  EXPECT_LT(fixed["ins"]["distance_from_start_m"].get<double>(),
            paper["ins"]["distance_from_start_m"].get<double>() / 10.0);
}

TEST_F(CliTest, CalibrationPresetRemovesTheHeadingDrift) {
  const nlohmann::json raw = process_json(corridor());
  const nlohmann::json calibrated = process_json(corridor("--preset saleh2012"));
  const double raw_error_deg = std::abs(raw["heading"]["final_deg"].get<double>());
  const double calibrated_error_deg = std::abs(calibrated["heading"]["final_deg"].get<double>());
  std::printf("final heading error: %.2f deg without calibration, %.2f deg with saleh2012\n",
              raw_error_deg, calibrated_error_deg);
  EXPECT_LT(calibrated_error_deg, 2.0);
  // The z gyroscope bias alone, 0.00051 rad/s over 50 s of walking, turns the phone by ~1.5°.
  EXPECT_GT(raw_error_deg, 1.0);
  EXPECT_GT(raw_error_deg, 3.0 * calibrated_error_deg);
  EXPECT_GT(raw["ins"]["distance_from_start_m"].get<double>(),
            10.0 * calibrated["ins"]["distance_from_start_m"].get<double>());
}

TEST_F(CliTest, CalibrationFileWorksLikeThePreset) {
  const std::string file = write("calibration.json", R"({
    "accelerometer": {"scale": [0.975, 0.985, 0.9367], "bias": [0.29685, -0.3553, -0.02]},
    "gyroscope": {"scale": [1.037, 0.989, 1.0], "bias": [0.00636, -0.00473, -0.00051]}})");
  const nlohmann::json preset = process_json(corridor("--preset saleh2012"));
  const nlohmann::json from_file = process_json(corridor("--calibration " + file));
  EXPECT_EQ(preset["position_m"], from_file["position_m"]);
  EXPECT_EQ(preset["ins"], from_file["ins"]);
}

TEST_F(CliTest, TrajectoryFileHasOneRowPerStep) {
  const std::string trajectory = (dir_ / "track.csv").string();
  const nlohmann::json summary =
      process_json(corridor("--preset saleh2012 --trajectory " + trajectory));
  std::ifstream file(trajectory);
  std::string line;
  std::getline(file, line);
  EXPECT_EQ(line, "index,t_s,x_m,y_m,heading_rad,length_m");
  int rows = 0;
  std::string last;
  while (std::getline(file, line)) {
    ++rows;
    last = line;
  }
  EXPECT_EQ(rows, summary["steps"].get<int>());
  EXPECT_NE(last.find(std::to_string(rows - 1) + ","), std::string::npos);
}

TEST_F(CliTest, TextSummaryNamesTheFigures) {
  const RunResult result = run("process " + corridor("--preset saleh2012"));
  EXPECT_EQ(result.exit_code, 0);
  EXPECT_NE(result.out.find("steps:"), std::string::npos);
  EXPECT_NE(result.out.find("INS position:"), std::string::npos);
}

TEST_F(CliTest, AccelerometerOnlyRecordingHasNoHeading) {
  const fs::path out = dir_ / "corridor";
  ASSERT_EQ(run("simulate --out " + out.string()).exit_code, 0);
  const nlohmann::json summary =
      process_json("--accelerometer " + (out / "accelerometer.csv").string());
  EXPECT_TRUE(summary["heading"].is_null());
  EXPECT_NEAR(summary["steps"].get<double>(), 88.0, 1.0);
}

TEST_F(CliTest, SimulateWritesTruth) {
  const fs::path out = dir_ / "square";
  const RunResult result = run("simulate --scenario square --seed 3 --out " + out.string());
  ASSERT_EQ(result.exit_code, 0) << result.err;
  std::ifstream file(out / "truth.json");
  const nlohmann::json truth = nlohmann::json::parse(file);
  EXPECT_EQ(truth["scenario"], "square");
  EXPECT_EQ(truth["seed"], 3);
  EXPECT_EQ(truth["steps"], 80);
}

// Bad input: a clear message on stderr, naming the file (and line), and a non-zero exit.
struct BadInput {
  std::string name;
  std::string content;
  std::string expected_in_message;
};

TEST_F(CliTest, BadInputsGiveAClearErrorAndNonZeroExit) {
  const std::vector<BadInput> cases = {
      {"empty.csv", "", "empty.csv"},
      {"header_only.csv", "t,x,y,z\n", "header_only.csv"},
      {"malformed.csv", "t,x,y,z\n0.00,0,0,9.8\n0.02,0,zero,9.8\n", "malformed.csv:3"},
      {"nan.csv", "0.00,0,0,9.8\n0.02,0,nan,9.8\n0.04,0,0,9.8\n", "nan.csv:2"},
      {"inf.csv", "0.00,0,0,9.8\n0.02,0,0,inf\n0.04,0,0,9.8\n", "inf.csv:2"},
      {"backwards.csv", "0.00,0,0,9.8\n0.04,0,0,9.8\n0.02,0,0,9.8\n", "backwards.csv:3"},
      {"binary.csv",
       std::string("\x7f"
                   "ELF\0\x01\x02\xff\xfe",
                   9),
       "binary.csv"},
  };
  for (const BadInput& bad : cases) {
    const std::string path = write(bad.name, bad.content);
    const RunResult result = run("process --accelerometer " + path);
    EXPECT_NE(result.exit_code, 0) << bad.name;
    EXPECT_NE(result.err.find(bad.expected_in_message), std::string::npos)
        << bad.name << " gave: " << result.err;
    EXPECT_TRUE(result.out.empty()) << bad.name;
  }
}

TEST_F(CliTest, UnreadableFileIsNamed) {
  const RunResult result = run("process --accelerometer " + (dir_ / "missing.csv").string());
  EXPECT_NE(result.exit_code, 0);
  EXPECT_NE(result.err.find("missing.csv"), std::string::npos) << result.err;
}

TEST_F(CliTest, BadCalibrationFileNamesTheField) {
  const std::string file =
      write("calibration.json", R"({"accelerometer": {"scale": [1, 0, 1], "bias": [0, 0, 0]}})");
  const RunResult result = run("process " + corridor("--calibration " + file));
  EXPECT_NE(result.exit_code, 0);
  EXPECT_NE(result.err.find("/accelerometer/scale"), std::string::npos) << result.err;
}

TEST_F(CliTest, DuplicateTimestampsAreTolerated) {
  std::string content = "t,x,y,z\n";
  for (int i = 0; i < 200; ++i) {
    const std::string line = std::to_string(i * 0.02) + ",0,0,9.8\n";
    content += line;
    if (i % 50 == 0) content += line;  // the phone delivered this sample twice
  }
  const RunResult result = run("process --json --accelerometer " + write("dup.csv", content));
  EXPECT_EQ(result.exit_code, 0) << result.err;
  EXPECT_EQ(nlohmann::json::parse(result.out)["streams"]["accelerometer"]["samples"], 200);
}

}  // namespace
