// Runs `pedonav eval` (and `process --input`) as scripts do, on recordings the tests write from
// `pedonav simulate`: the two-file CSV, and the same walk as an ILC path file and a phyphox CSV.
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
#include <vector>

#include "tests/cli/run_pedonav.h"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

using pedonav::testing::read_text;
using pedonav::testing::RunResult;

// One sample line of the simulated two-file CSV: t in seconds, then x, y, z.
struct Row {
  double t_s = 0.0;
  std::array<double, 3> v{};
};

std::vector<Row> read_rows(const fs::path& path) {
  std::ifstream file(path);
  std::string line;
  std::getline(file, line);  // t,x,y,z
  std::vector<Row> rows;
  Row row;
  char comma = 0;
  while (file >> row.t_s >> comma >> row.v[0] >> comma >> row.v[1] >> comma >> row.v[2]) {
    rows.push_back(row);
  }
  return rows;
}

class EvalCliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           ("pedonav_eval_" + std::string(info->name()) + "_" + std::to_string(getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    ASSERT_EQ(run("simulate --scenario corridor --out " + (dir_ / "corridor").string()).exit_code,
              0);
    truth_ = json::parse(read_text(dir_ / "corridor" / "truth.json"));
    write_ilc();
    write_phyphox();
  }
  void TearDown() override { fs::remove_all(dir_); }

  RunResult run(const std::string& args) const { return pedonav::testing::run_pedonav(args, dir_); }

  // The corridor as an ILC path file (Unix ms), with a waypoint every 22 true steps on the true
  // straight line, in a map frame turned by 90° (the walk heads east on the map).
  void write_ilc() const {
    std::vector<std::pair<long long, std::string>> lines;
    const long long epoch_ms = 1'574'570'929'000;
    char line[200];
    for (const auto& [file, type] : {std::pair{"accelerometer.csv", "TYPE_ACCELEROMETER"},
                                     std::pair{"gyroscope.csv", "TYPE_GYROSCOPE"}}) {
      for (const Row& row : read_rows(dir_ / "corridor" / file)) {
        const long long t_ms = epoch_ms + std::llround(row.t_s * 1000.0);
        std::snprintf(line, sizeof line, "%lld\t%s\t%.7f\t%.7f\t%.7f\t3\n", t_ms, type, row.v[0],
                      row.v[1], row.v[2]);
        lines.emplace_back(t_ms, line);
      }
    }
    const std::vector<std::int64_t> step_t_ns = truth_["step_t_ns"];
    const double distance_m = truth_["distance_m"];
    for (int k = 0; k <= 88; k += 22) {
      const double t_s =
          k == 0 ? 1.0 : static_cast<double>(step_t_ns[static_cast<std::size_t>(k - 1)]) / 1e9;
      const long long t_ms = epoch_ms + std::llround(t_s * 1000.0);
      std::snprintf(line, sizeof line, "%lld\tTYPE_WAYPOINT\t%.4f\t%.4f\n", t_ms,
                    100.0 + distance_m * k / 88.0, 50.0);
      lines.emplace_back(t_ms, line);
    }
    std::stable_sort(lines.begin(), lines.end(),
                     [](const auto& a, const auto& b) { return a.first < b.first; });
    std::ofstream out(dir_ / "path.txt");
    out << "#\tstartTime:" << epoch_ms << "\n";
    for (const auto& [t_ms, text] : lines) out << text;
  }

  // The corridor's accelerometer as a phyphox "Acceleration with g" export: semicolons, decimal
  // commas, E-notation.
  void write_phyphox() const {
    std::ofstream out(dir_ / "phyphox.csv");
    out << "\"Time (s)\";\"Acceleration x (m/s^2)\";\"Acceleration y (m/s^2)\";"
           "\"Acceleration z (m/s^2)\";\"Absolute acceleration (m/s^2)\"\n";
    char cell[64];
    for (const Row& row : read_rows(dir_ / "corridor" / "accelerometer.csv")) {
      std::string line;
      for (const double value : {row.t_s, row.v[0], row.v[1], row.v[2], 9.81}) {
        std::snprintf(cell, sizeof cell, "%.9E", value);
        std::string text = cell;
        for (char& c : text) c = c == '.' ? ',' : c;
        line += (line.empty() ? "" : ";") + text;
      }
      out << line << "\n";
    }
  }

  // A manifest with the corridor as csv and as ilc, and one recording whose file is missing.
  std::string write_manifest(bool with_missing = true) const {
    json recordings = json::array();
    recordings.push_back({{"id", "sim/corridor"},
                          {"format", "csv"},
                          {"files",
                           {{"accelerometer", "corridor/accelerometer.csv"},
                            {"gyroscope", "corridor/gyroscope.csv"}}},
                          {"options", {{"time_unit", "s"}}},
                          {"placement", "hand"},
                          {"truth", {{"steps", 88}, {"distance_m", truth_["distance_m"]}}}});
    recordings.push_back({{"id", "similc/corridor"},
                          {"format", "ilc"},
                          {"files", {{"log", "path.txt"}}},
                          {"placement", "flat"},
                          {"truth", {{"distance_m", truth_["distance_m"]}, {"waypoints", 5}}}});
    if (with_missing) {
      recordings.push_back({{"id", "sim/missing"},
                            {"format", "csv"},
                            {"files", {{"accelerometer", "nowhere.csv"}}},
                            {"truth", {{"steps", 10}}}});
    }
    const fs::path path = dir_ / "manifest.json";
    std::ofstream(path) << json{{"version", 1}, {"recordings", recordings}}.dump(1);
    return path.string();
  }

  fs::path dir_;
  json truth_;
};

TEST_F(EvalCliTest, EvaluatesEveryRecordingAndWritesTheReports) {
  const std::string manifest = write_manifest();
  const fs::path json_path = dir_ / "eval.json";
  const fs::path markdown_path = dir_ / "eval.md";
  // --step-length: the simulated walker's 0.75 m stride, so distances can be checked exactly.
  const RunResult result = run("eval --step-length 0.75 --manifest " + manifest + " --json " +
                               json_path.string() + " --markdown " + markdown_path.string());
  ASSERT_EQ(result.exit_code, 0) << result.err;
  EXPECT_NE(result.out.find("sim/corridor: "), std::string::npos) << result.out;
  EXPECT_NE(result.out.find("sim/missing: FAILED: "), std::string::npos) << result.out;
  EXPECT_NE(result.out.find("3 recordings, 1 failed"), std::string::npos) << result.out;

  const json report = json::parse(read_text(json_path));
  EXPECT_EQ(report["mode"], "default");
  const json& corridor = report["recordings"][0];
  EXPECT_EQ(corridor["id"], "sim/corridor");
  EXPECT_NEAR(corridor["steps"].get<double>(), 88.0, 1.0);
  EXPECT_EQ(corridor["truth_steps"], 88);
  EXPECT_NEAR(corridor["steps_error_pct"].get<double>(),
              (corridor["steps"].get<double>() - 88.0) / 88.0 * 100.0, 1e-9);
  EXPECT_NEAR(corridor["distance_m"].get<double>(), 66.0, 0.02 * 66.0);
  EXPECT_TRUE(corridor["reference_error_m"].is_null());

  const json& ilc = report["recordings"][1];
  EXPECT_EQ(ilc["span"]["basis"], "first to last reference position");
  ASSERT_TRUE(ilc["reference_error_m"].is_number()) << ilc.dump(1);
  EXPECT_LT(ilc["reference_error_m"].get<double>(), 1.5);
  EXPECT_LT(ilc["reference_error_pct_of_distance"].get<double>(), 2.5);
  EXPECT_EQ(ilc["reference_errors_m"].size(), 5U);
  EXPECT_EQ(ilc["import"]["format"], "ilc");

  EXPECT_EQ(report["recordings"][2]["status"], "failed");
  EXPECT_NE(report["recordings"][2]["error"].get<std::string>().find("nowhere.csv"),
            std::string::npos);

  const json& summary = report["summary"];
  EXPECT_EQ(summary["recordings"], 3);
  EXPECT_EQ(summary["failed"], 1);
  for (const char* metric :
       {"steps_abs_error_pct", "distance_abs_error_pct", "reference_error_pct_of_distance"}) {
    for (const char* key : {"n", "median", "p90", "max"}) {
      EXPECT_TRUE(summary[metric].contains(key)) << metric << " " << key;
    }
  }
  EXPECT_EQ(summary["steps_abs_error_pct"]["n"], 1);
  EXPECT_EQ(summary["distance_abs_error_pct"]["n"], 2);
  EXPECT_EQ(summary["reference_error_pct_of_distance"]["n"], 1);
  EXPECT_EQ(report["summary_by_set"]["sim"]["recordings"], 2);
  EXPECT_EQ(report["summary_by_set"]["similc"]["recordings"], 1);
  EXPECT_EQ(report["summary_by_placement"]["hand"]["recordings"], 1);

  const std::string markdown = read_text(markdown_path);
  EXPECT_NE(markdown.find("| sim | 2 | 1 |"), std::string::npos) << markdown;
  EXPECT_NE(markdown.find("| similc | 1 | 0 |"), std::string::npos) << markdown;
}

TEST_F(EvalCliTest, PaperModeAndJsonOnStdout) {
  const RunResult result =
      run("eval --mode paper --json - --manifest " + write_manifest(/*with_missing=*/false));
  ASSERT_EQ(result.exit_code, 0) << result.err;
  const json report = json::parse(result.out);  // nothing but the JSON on stdout
  EXPECT_EQ(report["mode"], "paper");
  EXPECT_NEAR(report["recordings"][0]["steps"].get<double>(), 88.0, 1.0);
}

TEST_F(EvalCliTest, CrossValidateScoresEachSetWithConstantsFittedOnTheOthers) {
  const std::string manifest = write_manifest(/*with_missing=*/false);
  const RunResult result = run("eval --cross-validate --json - --manifest " + manifest);
  ASSERT_EQ(result.exit_code, 0) << result.err;
  const json report = json::parse(result.out);
  const json& validation = report["cross_validation"];
  EXPECT_EQ(validation["protocol"], "leave one set out");
  ASSERT_EQ(validation["folds"].size(), 2U);
  EXPECT_EQ(validation["folds"][0]["held_out_set"], "sim");
  // Without "sim" the step length is fitted on the ilc copy of the same walk alone.
  EXPECT_EQ(validation["folds"][0]["training_distance_recordings"], 1);
  EXPECT_EQ(validation["folds"][0]["step_length"]["model"], "weinberg");
  EXPECT_LT(std::abs(report["recordings"][0]["distance_error_pct"].get<double>()), 3.0);
  EXPECT_TRUE(validation["all_sets"]["knobs"].contains("adaptive_steps.k_sigma"));

  const RunResult text =
      run("eval --cross-validate --length-model constant --manifest " + manifest);
  ASSERT_EQ(text.exit_code, 0) << text.err;
  EXPECT_NE(text.out.find("without similc: "), std::string::npos) << text.out;
  EXPECT_NE(text.out.find("on all sets: "), std::string::npos) << text.out;
  EXPECT_NE(text.out.find("out of set (leave one set out)"), std::string::npos) << text.out;

  const RunResult paper = run("eval --cross-validate --mode paper --manifest " + manifest);
  EXPECT_EQ(paper.exit_code, 2);
  EXPECT_NE(paper.err.find("--cross-validate fits the default mode's constants"), std::string::npos)
      << paper.err;
}

// The gate as CI runs it: a baseline taken from a run passes the same run, fails one where a
// recording got worse, and a file that is not a baseline is an error of its own (exit 2).
TEST_F(EvalCliTest, BaselineGatePassesTheSameRunAndFailsARecordingThatGotWorse) {
  const std::string manifest = write_manifest(/*with_missing=*/false);
  const RunResult run_json = run("eval --step-length 0.75 --json - --manifest " + manifest);
  ASSERT_EQ(run_json.exit_code, 0) << run_json.err;
  json baseline = {{"default", json::parse(run_json.out)["baseline"]}};
  const fs::path path = dir_ / "baseline.json";
  std::ofstream(path) << baseline.dump();
  const std::string gate = "eval --step-length 0.75 --manifest " + manifest + " --baseline ";
  const RunResult same = run(gate + path.string());
  EXPECT_EQ(same.exit_code, 0) << same.err;
  EXPECT_NE(same.out.find("no regression"), std::string::npos);

  json& recorded = baseline["default"]["per_recording"];
  ASSERT_FALSE(recorded.empty());
  const std::string id = recorded.begin().key();
  ASSERT_TRUE(recorded[id].contains("steps"));
  recorded[id]["steps"] = recorded[id]["steps"].get<double>() - 2.0;  // it used to be better
  std::ofstream(path) << baseline.dump();
  const RunResult worse = run(gate + path.string());
  EXPECT_EQ(worse.exit_code, 3) << worse.err;
  EXPECT_NE(worse.err.find("regression: recording " + id + ": steps error"), std::string::npos)
      << worse.err;

  std::ofstream(path) << R"({"default": {"failed": 0}})";
  const RunResult bad = run(gate + path.string());
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("--baseline " + path.string() + ": /steps_abs_error_pct: missing"),
            std::string::npos)
      << bad.err;
  const RunResult missing = run(gate + (dir_ / "none.json").string());
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_NE(missing.err.find("cannot be read"), std::string::npos) << missing.err;
  // The baseline is of the runs without it: a magnetic run is not compared with it.
  const RunResult magnetic =
      run("eval --magnetic-heading 30 --manifest " + manifest + " --baseline " + path.string());
  EXPECT_EQ(magnetic.exit_code, 2);
  EXPECT_NE(magnetic.err.find("--baseline holds the figures without --magnetic-heading"),
            std::string::npos)
      << magnetic.err;
}

TEST_F(EvalCliTest, StrictFailsWhenARecordingFailsToImport) {
  EXPECT_EQ(run("eval --strict --manifest " + write_manifest(true)).exit_code, 1);
  EXPECT_EQ(run("eval --strict --manifest " + write_manifest(false)).exit_code, 0);
}

TEST_F(EvalCliTest, BadManifestIsAnErrorWithThePointer) {
  const fs::path path = dir_ / "bad.json";
  std::ofstream(path) << R"({"version": 1, "recordings": [{"id": "a/b", "format": "gpx",
                             "files": {}}]})";
  const RunResult result = run("eval --manifest " + path.string());
  EXPECT_EQ(result.exit_code, 2);
  EXPECT_NE(result.err.find("bad.json: /recordings/0/format: unknown format 'gpx'"),
            std::string::npos)
      << result.err;
  EXPECT_NE(run("eval --manifest " + (dir_ / "none.json").string()).exit_code, 0);
}

TEST_F(EvalCliTest, FixesScoreTheHeldOutWaypointsAndGateAgainstTheirBaseline) {
  // The ILC corridor's waypoints 0, 2, 4 given, 1 and 3 scored: a straight walk, so the smoothed
  // track and the rubber band land within a metre; the csv recording has no waypoints.
  const std::string manifest = write_manifest(false);
  const RunResult result = run("eval --manifest " + manifest + " --fixes every=2 --json -");
  ASSERT_EQ(result.exit_code, 0) << result.err;
  const json report = json::parse(result.out);
  const json& summary = report["summary"];
  EXPECT_EQ(summary["held_out_error_m"]["n"], 2);
  EXPECT_LT(summary["held_out_error_m"]["max"].get<double>(), 1.0);
  EXPECT_EQ(summary["held_out_error_m_filtered"]["n"].get<int>() +
                summary["held_out_unplaced_filtered"].get<int>(),
            2);
  for (const char* name : {"interpolation", "dead_reckoning", "rubber_band"}) {
    EXPECT_EQ(summary["baselines"][name]["held_out_error_m"]["n"], 2) << name;
  }
  EXPECT_EQ(report["recordings"][1]["fixes"]["given"], 3);
  EXPECT_FALSE(report["recordings"][0].contains("fixes"));

  const fs::path baseline = dir_ / "fixes_baseline.json";
  std::ofstream(baseline) << json{{"every=2", report["fixes_baseline"]}}.dump();
  EXPECT_EQ(run("eval --manifest " + manifest + " --fixes every=2 --baseline " + baseline.string())
                .exit_code,
            0);
  json worse = report["fixes_baseline"];
  worse["held_out_error_m"]["median"] = -1.0;
  std::ofstream(baseline) << json{{"every=2", worse}}.dump();
  const RunResult gated =
      run("eval --manifest " + manifest + " --fixes every=2 --baseline " + baseline.string());
  EXPECT_EQ(gated.exit_code, 3);
  EXPECT_NE(gated.err.find("regression: held_out_error_m median"), std::string::npos) << gated.err;
}

TEST_F(EvalCliTest, ABadFixesProtocolIsAnErrorNamingThePart) {
  const std::string manifest = write_manifest(false);
  RunResult result = run("eval --manifest " + manifest + " --fixes every=2,outliers=lots");
  EXPECT_EQ(result.exit_code, 2);
  EXPECT_NE(result.err.find("'outliers=lots': expected a number >= 0"), std::string::npos)
      << result.err;
  result = run("eval --manifest " + manifest + " --fixes every=2 --fix-filter gate=x");
  EXPECT_EQ(result.exit_code, 2);
  EXPECT_NE(result.err.find("'gate=x'"), std::string::npos) << result.err;
  result = run("eval --manifest " + manifest + " --fixes every=2 --cross-validate");
  EXPECT_EQ(result.exit_code, 2);
}

TEST_F(EvalCliTest, ProcessReadsOtherFormatsWithInput) {
  for (const char* input : {"path.txt", "phyphox.csv"}) {
    const RunResult result = run("process --json --input " + (dir_ / input).string());
    ASSERT_EQ(result.exit_code, 0) << input << ": " << result.err;
    const json summary = json::parse(result.out);
    EXPECT_NEAR(summary["steps"].get<double>(), 88.0, 1.0) << input;
    EXPECT_EQ(summary["import"]["format"], std::string(input) == "path.txt" ? "ilc" : "phyphox");
  }
  const RunResult explicit_format =
      run("process --json --format ilc --input " + (dir_ / "path.txt").string());
  EXPECT_EQ(explicit_format.exit_code, 0) << explicit_format.err;
}

TEST_F(EvalCliTest, ProcessSaysWhatInputItNeeds) {
  RunResult result = run("process");
  EXPECT_NE(result.exit_code, 0);
  EXPECT_NE(result.err.find("give either --input PATH or --accelerometer FILE"), std::string::npos)
      << result.err;
  result = run("process --format ilc --accelerometer " +
               (dir_ / "corridor" / "accelerometer.csv").string());
  EXPECT_NE(result.exit_code, 0);
  EXPECT_NE(result.err.find("are for --format csv"), std::string::npos) << result.err;
  result = run("process --format ipin --input " + (dir_ / "path.txt").string());
  EXPECT_NE(result.exit_code, 0);
  EXPECT_NE(result.err.find("path.txt:1:"), std::string::npos) << result.err;
}

}  // namespace
