// `pedonav pull phyphox` as a user runs it, against a stand-in phyphox phone that replays a
// simulated walk through phyphox's remote-access API: into the two-file CSV and into a session on
// a live server, the steps, distance and heading equal `pedonav process` on the same readings,
// also when the phone drops off the network in the middle.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <regex>

#include "formats/csv_importer.h"
#include "formats/line_reader.h"
#include "tests/cli/run_pedonav.h"
#include "tests/server/live_server.h"
#include "tests/server/phyphox_standin.h"

extern char** environ;

namespace pedonav::server {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using testing::PhyphoxSensor;
using testing::PhyphoxStandin;

std::vector<core::Sample> read_csv(const fs::path& path, core::Sensor sensor) {
  const std::string bytes = formats::read_input_file(path.string());
  return formats::read_csv({bytes, path.string()}, sensor, {}).samples;
}

class PullTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* test = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           ("pedonav_pull_" + std::string(test->name()) + "_" + std::to_string(getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    const testing::RunResult simulated =
        testing::run_pedonav("simulate --scenario square --out " + (dir_ / "walk").string(), dir_);
    ASSERT_EQ(simulated.exit_code, 0) << simulated.err;
    const testing::RunResult processed = testing::run_pedonav(
        "process --json --accelerometer " + (dir_ / "walk" / "accelerometer.csv").string() +
            " --gyroscope " + (dir_ / "walk" / "gyroscope.csv").string(),
        dir_);
    ASSERT_EQ(processed.exit_code, 0) << processed.err;
    expected_ = json::parse(processed.out);
    ASSERT_GT(expected_["steps"].get<int>(), 20);
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::vector<PhyphoxSensor> walk_sensors(bool with_gyroscope = true) const {
    std::vector<PhyphoxSensor> sensors = {
        {"acc", "accelerometer",
         read_csv(dir_ / "walk" / "accelerometer.csv", core::Sensor::kAccelerometer)}};
    if (with_gyroscope) {
      sensors.push_back({"gyr", "gyroscope",
                         read_csv(dir_ / "walk" / "gyroscope.csv", core::Sensor::kGyroscope)});
    }
    return sensors;
  }

  fs::path dir_;
  json expected_;  // `pedonav process --json` of the walk
};

TEST_F(PullTest, PullsAWalkIntoCsvFilesThatProcessAsTheOriginal) {
  PhyphoxStandin phone("Gyroscope & Acceleration (with g)", walk_sensors(), 2.0);
  phone.go_offline_after(4, std::chrono::milliseconds(800));
  const testing::RunResult pulled = testing::run_pedonav(
      "pull phyphox " + phone.url() + " --interval 0.05 --out " + (dir_ / "pulled").string(), dir_);
  ASSERT_EQ(pulled.exit_code, 0) << pulled.err;
  EXPECT_NE(pulled.err.find("not answering"), std::string::npos) << pulled.err;
  EXPECT_NE(pulled.err.find("answers again"), std::string::npos) << pulled.err;
  EXPECT_NE(pulled.err.find("the phone stopped measuring"), std::string::npos) << pulled.err;

  const testing::RunResult processed = testing::run_pedonav(
      "process --json --accelerometer " + (dir_ / "pulled" / "accelerometer.csv").string() +
          " --gyroscope " + (dir_ / "pulled" / "gyroscope.csv").string(),
      dir_);
  ASSERT_EQ(processed.exit_code, 0) << processed.err;
  const json result = json::parse(processed.out);
  // Every sample once: none lost to the drop, none twice from overlapping polls.
  EXPECT_EQ(result["streams"], expected_["streams"]);
  EXPECT_EQ(result["steps"], expected_["steps"]);
  EXPECT_NEAR(result["distance_m"].get<double>(), expected_["distance_m"].get<double>(), 1e-9);
  EXPECT_NEAR(result["heading"]["final_rad"].get<double>(),
              expected_["heading"]["final_rad"].get<double>(), 1e-9);
  // The command's own last line says what it made of the walk.
  EXPECT_NE(pulled.out.find(expected_["steps"].dump() + " steps"), std::string::npos) << pulled.out;
}

TEST_F(PullTest, PullsAWalkIntoASessionWithTheResultOfProcess) {
  ServeConfig config;
  LiveServer server(dir_ / "db.sqlite", config);
  // 8 s a poll, more than the server's merger holds one sensor back for the other (5 s), as after
  // the phone comes back from an outage: the pull must still send both sensors' seconds together.
  PhyphoxStandin phone("Gyroscope & Acceleration (with g)", walk_sensors(), 8.0);
  const testing::RunResult pulled = testing::run_pedonav(
      "pull phyphox " + phone.url() + " --interval 0.05 --name hallway --server http://127.0.0.1:" +
          std::to_string(server.port()),
      dir_);
  ASSERT_EQ(pulled.exit_code, 0) << pulled.err;
  std::smatch match;
  ASSERT_TRUE(std::regex_search(pulled.out, match, std::regex("session ([A-Za-z0-9_-]+) on")))
      << pulled.out;
  const std::string id = match[1];

  httplib::Client client = server.client();
  const httplib::Result session = client.Get("/v1/sessions/" + id);
  ASSERT_TRUE(session);
  ASSERT_EQ(session->status, 200);
  const json info = json::parse(session->body);
  EXPECT_EQ(info["status"], "ended");
  EXPECT_EQ(info["name"], "hallway");
  EXPECT_TRUE(info["missing_seqs"].empty());
  EXPECT_EQ(info["summary"]["late_samples"], 0);

  const httplib::Result summary = client.Get("/v1/sessions/" + id + "/summary");
  ASSERT_TRUE(summary);
  const json table = json::parse(summary->body);
  EXPECT_EQ(table["step_mode"]["steps"], expected_["steps"]);
  EXPECT_NEAR(table["step_mode"]["distance_m"].get<double>(), expected_["distance_m"].get<double>(),
              1e-9);
  EXPECT_NEAR(table["heading"]["final_rad"].get<double>(),
              expected_["heading"]["final_rad"].get<double>(), 1e-9);
}

// "Acceleration (without g)": gravity is put back as the importer does, so a session pulled from it
// has the steps and distance of `pedonav process --linear-acceleration` on the same readings.
TEST_F(PullTest, PullsAnExperimentOfLinearAccelerationAsProcessReadsIt) {
  const fs::path linear_csv = dir_ / "walk" / "linear_acceleration.csv";
  const testing::RunResult processed = testing::run_pedonav(
      "process --json --linear-acceleration --accelerometer " + linear_csv.string(), dir_);
  ASSERT_EQ(processed.exit_code, 0) << processed.err;
  const json expected = json::parse(processed.out);
  ASSERT_GT(expected["steps"].get<int>(), 20);

  LiveServer server(dir_ / "db.sqlite");
  PhyphoxStandin phone(
      "Acceleration (without g)",
      {{"acc", "linear_acceleration", read_csv(linear_csv, core::Sensor::kAccelerometer)}}, 2.0);
  const testing::RunResult pulled = testing::run_pedonav(
      "pull phyphox " + phone.url() +
          " --interval 0.05 --server http://127.0.0.1:" + std::to_string(server.port()),
      dir_);
  ASSERT_EQ(pulled.exit_code, 0) << pulled.err;
  EXPECT_NE(pulled.err.find("linear acceleration: gravity put back"), std::string::npos)
      << pulled.err;
  EXPECT_NE(pulled.err.find("no gyroscope"), std::string::npos) << pulled.err;
  std::smatch match;
  ASSERT_TRUE(std::regex_search(pulled.out, match, std::regex("session ([A-Za-z0-9_-]+) on")));
  httplib::Client client = server.client();
  const httplib::Result summary = client.Get("/v1/sessions/" + std::string(match[1]) + "/summary");
  ASSERT_TRUE(summary);
  const json table = json::parse(summary->body);
  EXPECT_EQ(table["step_mode"]["steps"], expected["steps"]);
  EXPECT_EQ(table["step_mode"]["distance_m"], expected["distance_m"]);  // bit for bit
}

TEST_F(PullTest, RefusesValuesThatAreNotAccelerationWithGravity) {
  std::vector<PhyphoxSensor> sensors = walk_sensors();
  for (core::Sample& sample : sensors[0].samples) sample.value /= 9.80665;  // in g
  PhyphoxStandin phone("custom", sensors, 2.0);
  const testing::RunResult pulled = testing::run_pedonav(
      "pull phyphox " + phone.url() + " --interval 0.05 --out " + (dir_ / "pulled").string(), dir_);
  EXPECT_EQ(pulled.exit_code, 1);
  EXPECT_NE(pulled.err.find("look like g"), std::string::npos) << pulled.err;
}

// A phone that stays away longer than --give-up: the pull keeps what it had and exits 1 (the walk
// may have gone on without it), unlike a clean stop.
TEST_F(PullTest, APhoneAwayForLongerThanGiveUpEndsThePullWithAnError) {
  PhyphoxStandin phone("Gyroscope & Acceleration (with g)", walk_sensors(), 2.0);
  phone.go_offline_after(3, std::chrono::milliseconds(3000));
  const testing::RunResult pulled =
      testing::run_pedonav("pull phyphox " + phone.url() + " --interval 0.05 --give-up 0.5 --out " +
                               (dir_ / "pulled").string(),
                           dir_);
  EXPECT_EQ(pulled.exit_code, 1) << pulled.err;
  EXPECT_NE(pulled.err.find("has not answered for 0.5 s"), std::string::npos) << pulled.err;
  EXPECT_GT(read_csv(dir_ / "pulled" / "accelerometer.csv", core::Sensor::kAccelerometer).size(),
            100u);
}

// Ctrl-C: the pull stops, what it has is written, and it exits 0.
TEST_F(PullTest, InterruptStopsCleanlyWithWhatWasPulled) {
  PhyphoxStandin phone("Gyroscope & Acceleration (with g)", walk_sensors(), 0.05);
  const fs::path err_path = dir_ / "pull.err";
  std::vector<std::string> args = {PEDONAV_BINARY, "pull", "phyphox", phone.url(),
                                   "--interval",   "0.05", "--out",   (dir_ / "pulled").string()};
  std::vector<char*> argv;
  for (std::string& arg : args) argv.push_back(arg.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&actions, 2, err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC,
                                   0644);
  pid_t pid = -1;
  ASSERT_EQ(posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ), 0);
  posix_spawn_file_actions_destroy(&actions);
  for (int i = 0; i < 1000 && phone.gets() < 20; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_GE(phone.gets(), 20);
  kill(pid, SIGINT);
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status)) << testing::read_text(err_path);
  EXPECT_EQ(WEXITSTATUS(status), 0) << testing::read_text(err_path);
  const std::vector<core::Sample> written =
      read_csv(dir_ / "pulled" / "accelerometer.csv", core::Sensor::kAccelerometer);
  EXPECT_GT(written.size(), 20u);
  EXPECT_LT(written.size(), walk_sensors()[0].samples.size());
}

}  // namespace
}  // namespace pedonav::server
