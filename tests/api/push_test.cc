// Sensor Logger's HTTP push through the routes, over a real SQLite store: tokens, and a pushed
// recording against `pedonav process` (the importer and the pipeline) on the same readings.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <regex>
#include <string>

#include "core/pipeline.h"
#include "core/simulator.h"
#include "formats/importers.h"
#include "tests/api/service_fixture.h"
#include "tests/formats/sensorlogger_readings.h"

namespace pedonav::api {
namespace {

using nlohmann::json;

class PushTest : public ServiceTest {
 protected:
  void SetUp() override { open("alice:alice-key-0123456789,bob:bob-key-0123456789ab"); }

  std::string new_token(const std::string& key = "alice-key-0123456789") {
    const json created = call_json("POST", "/v1/push-tokens",
                                   {{"app", "sensorlogger"}, {"label", "phone"}}, 201, key);
    return created["token"].get<std::string>();
  }

  Response push(const std::string& token, const json& message, const std::string& query = "") {
    return call("POST", "/v1/push/sensorlogger/" + token + query, message.dump());
  }

  // Steps, distance and heading of a pushed recording equal those of the importer and pipeline on
  // the app's CSV export of the same readings (what `pedonav process --input DIR` runs).
  void expect_push_matches_process(bool ios, const std::filesystem::path& dir) {
    core::WalkScenario scenario = core::corridor_scenario();
    scenario.seed = ios ? 21 : 22;
    const core::SimulatedWalk walk = core::simulate_walk(scenario);
    const auto readings = formats::testing::sensorlogger_readings(walk, ios);
    std::vector<json> messages = formats::testing::sensorlogger_messages(readings, 1.0);
    ASSERT_GT(messages.size(), 40U);
    std::swap(messages[3], messages[4]);  // "can be received out of order"
    const std::string token = new_token();
    for (std::size_t i = 0; i < messages.size(); ++i) {
      const Response response = push(token, messages[i]);
      ASSERT_EQ(response.status, 200) << i << ": " << response.body;
      if (i == 5) {
        const Response again = push(token, messages[i]);  // sent twice
        ASSERT_EQ(again.status, 200) << again.body;
        EXPECT_TRUE(json::parse(again.body)["duplicate"].get<bool>());
      }
    }
    const std::string id = "sl-" + messages[0]["sessionId"].get<std::string>();
    call_json("POST", "/v1/sessions/" + id + "/end", nullptr, 200, "alice-key-0123456789");
    const json summary =
        call_json("GET", "/v1/sessions/" + id + "/summary", nullptr, 200, "alice-key-0123456789");
    EXPECT_EQ(
        call_json("GET", "/v1/sessions/" + id, nullptr, 200, "alice-key-0123456789")["device_id"],
        messages[0]["deviceId"]);
    EXPECT_EQ(call("GET", "/v1/sessions/" + id, "", "bob-key-0123456789ab").status, 404);

    formats::testing::write_sensorlogger_export(readings, dir, ios);
    formats::ImportRequest request;
    request.format = formats::Format::kSensorLogger;
    request.input = dir.string();
    const formats::Recording recording = formats::import_recording(request);
    core::PipelineSettings settings = core::settings_for(core::Mode::kDefault);
    core::Pipeline pipeline(settings);
    pipeline.add(recording.samples);
    pipeline.finish();
    const core::PipelineSummary expected = pipeline.summary();
    EXPECT_NEAR(static_cast<double>(expected.steps), 88.0, 2.0);
    EXPECT_EQ(summary["step_mode"]["steps"].get<std::uint64_t>(), expected.steps);
    EXPECT_NEAR(summary["step_mode"]["distance_m"].get<double>(), expected.distance_m, 1e-6);
    EXPECT_NEAR(summary["heading"]["final_rad"].get<double>(), expected.heading_rad, 1e-6);
  }
};

TEST_F(PushTest, TokensAreCreatedListedRevokedAndStoredHashed) {
  const json created =
      call_json("POST", "/v1/push-tokens", {{"app", "sensorlogger"}, {"label", "Ada's iPhone"}},
                201, "alice-key-0123456789");
  const std::string token = created["token"];
  EXPECT_TRUE(std::regex_match(token, std::regex("[0-9a-f]{64}")));
  EXPECT_EQ(created["push_path"], "/v1/push/sensorlogger/" + token);
  const std::string id = created["id"];

  const json listed = call_json("GET", "/v1/push-tokens", nullptr, 200, "alice-key-0123456789");
  ASSERT_EQ(listed["tokens"].size(), 1U);
  EXPECT_EQ(listed["tokens"][0]["id"], id);
  EXPECT_EQ(listed["tokens"][0]["label"], "Ada's iPhone");
  EXPECT_FALSE(listed["tokens"][0].contains("token"));
  EXPECT_TRUE(
      call_json("GET", "/v1/push-tokens", nullptr, 200, "bob-key-0123456789ab")["tokens"].empty());
  EXPECT_EQ(call("GET", "/v1/push-tokens").status, 401);

  // Nothing of the secret is on disk, only its hash.
  for (const auto& token_row : store_->list_push_tokens("alice")) {
    EXPECT_NE(token_row.token_sha256, token);
    EXPECT_EQ(token_row.token_sha256.size(), 64U);
  }
  std::ifstream db(dir_ / "test.db", std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(db)), std::istreambuf_iterator<char>());
  std::ifstream wal(dir_ / "test.db-wal", std::ios::binary);
  const std::string wal_bytes((std::istreambuf_iterator<char>(wal)),
                              std::istreambuf_iterator<char>());
  EXPECT_EQ((bytes + wal_bytes).find(token), std::string::npos);

  const json test = {{"messageId", 0},
                     {"sessionId", "s"},
                     {"deviceId", "d"},
                     {"payload", {{{"name", "test"}, {"time", 1}, {"values", json::object()}}}}};
  EXPECT_EQ(push(token, test).status, 200);
  EXPECT_EQ(call("DELETE", "/v1/push-tokens/" + id, "", "bob-key-0123456789ab").status,
            404);  // not bob's
  EXPECT_EQ(call("DELETE", "/v1/push-tokens/" + id, "", "alice-key-0123456789").status, 204);
  const Response revoked = push(token, test);
  EXPECT_EQ(revoked.status, 499);
  EXPECT_EQ(revoked.content_type, "text/plain; charset=utf-8");
  EXPECT_NE(revoked.body.find("unknown or revoked"), std::string::npos);
  EXPECT_EQ(push(std::string(64, 'a'), test).status, 499);
  EXPECT_EQ(push("short-or-mistyped", test).status, 499);
  EXPECT_EQ(call_json("POST", "/v1/push-tokens", {{"app", "phyphox"}}, 422,
                      "alice-key-0123456789")["pointer"],
            "/app");
}

TEST_F(PushTest, AnIosRecordingGivesWhatProcessGivesOnTheSameReadings) {
  expect_push_matches_process(/*ios=*/true, dir_ / "ios-export");
}

TEST_F(PushTest, AnAndroidRecordingGivesWhatProcessGivesOnTheSameReadings) {
  expect_push_matches_process(/*ios=*/false, dir_ / "android-export");
}

TEST_F(PushTest, ANewRecordingOrSilenceEndsTheSessionAndAPushIntoItIsShownToTheUser) {
  const std::string token = new_token();
  const auto message = [](const std::string& session, int id) {
    const std::int64_t t = formats::testing::kSensorLoggerEpochNs + id * 1'000'000'000LL;
    return json{{"messageId", id},
                {"sessionId", session},
                {"deviceId", "phone-1"},
                {"payload",
                 {{{"name", "totalacceleration"},
                   {"time", t},
                   {"values", {{"x", 0.0}, {"y", 0.0}, {"z", 9.81}}}}}}};
  };
  ASSERT_EQ(push(token, message("first", 0)).status, 200);
  ASSERT_EQ(push(token, message("second", 0)).status, 200);  // the first one has stopped
  const Response into_first = push(token, message("first", 1));
  EXPECT_EQ(into_first.status, 499);
  EXPECT_NE(into_first.body.find("has ended"), std::string::npos) << into_first.body;

  now_ms_ += 119'000;
  EXPECT_EQ(push_->end_idle_sessions(), 0U);
  const Response second = push(token, message("second", 1));
  ASSERT_EQ(second.status, 200) << second.body;
  now_ms_ += 120'000;
  EXPECT_EQ(push_->end_idle_sessions(), 1U);
  EXPECT_EQ(push(token, message("second", 2)).status, 499);
  EXPECT_EQ(
      call_json("GET", "/v1/sessions/sl-second", nullptr, 200, "alice-key-0123456789")["status"],
      "ended");

  const Response bad_platform = push(token, message("third", 0), "?platform=windows");
  EXPECT_EQ(bad_platform.status, 499);
  EXPECT_NE(bad_platform.body.find("expected ios or android"), std::string::npos);
  const Response unusable = push(token, json{{"messageId", -1}});
  EXPECT_EQ(unusable.status, 499);
  EXPECT_NE(unusable.body.find("/messageId"), std::string::npos) << unusable.body;
}

}  // namespace
}  // namespace pedonav::api
