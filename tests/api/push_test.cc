// Sensor Logger's HTTP push through the routes, over a real SQLite store: tokens, and a pushed
// recording against `pedonav process` (the importer and the pipeline) on the same readings.
#include <gtest/gtest.h>

#include <cmath>
#include <latch>
#include <nlohmann/json.hpp>
#include <regex>
#include <string>
#include <thread>

#include "core/pipeline.h"
#include "core/simulator.h"
#include "formats/importers.h"
#include "formats/sensorlogger_push.h"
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

  // Message `id` of recording `session`: one phone-at-rest reading, `id` seconds after `start_s`.
  static json still_message(const std::string& session, int id, std::int64_t start_s = 0,
                            const std::string& device = "phone-1") {
    const std::int64_t t =
        formats::testing::kSensorLoggerEpochNs + (start_s + id) * 1'000'000'000LL;
    return json{{"messageId", id},
                {"sessionId", session},
                {"deviceId", device},
                {"payload",
                 {{{"name", "totalacceleration"},
                   {"time", t},
                   {"values", {{"x", 0.0}, {"y", 0.0}, {"z", 9.81}}}}}}};
  }

  std::string status(const std::string& session_id) {
    return call_json("GET", "/v1/sessions/" + session_id, nullptr, 200,
                     "alice-key-0123456789")["status"];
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
      EXPECT_TRUE(json::parse(response.body)["late_samples"].is_number_unsigned()) << i;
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

  push_idle_ms_ += 119'000;
  EXPECT_EQ(push_->end_idle_sessions(), 0U);
  const Response second = push(token, message("second", 1));
  ASSERT_EQ(second.status, 200) << second.body;
  push_idle_ms_ += 120'000;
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

// The wall clock stepped forward (NTP, a user) is no silence: idle ends follow the idle clock.
TEST_F(PushTest, AWallClockStepEndsNoRecording) {
  const std::string token = new_token();
  ASSERT_EQ(push(token, still_message("walk", 0)).status, 200);
  now_ms_ += 3'600'000;
  EXPECT_EQ(push_->end_idle_sessions(), 0U);
  EXPECT_EQ(push(token, still_message("walk", 1)).status, 200);
  EXPECT_EQ(status("sl-walk"), "active");
}

// Sensor Logger's times are the phone's wall clock: when it steps an hour ahead, every later
// message is an hour ahead too, and each is taken (as a gap), where a batch so far ahead of its
// session is refused (--max-time-jump).
TEST_F(PushTest, AClockStepAheadInTheMessagesIsTakenAsAGap) {
  const std::string token = new_token();
  ASSERT_EQ(push(token, still_message("walk", 0)).status, 200);
  for (int id = 1; id <= 3; ++id) {
    const Response ahead = push(token, still_message("walk", id, 3600));
    EXPECT_EQ(ahead.status, 200) << ahead.body;
  }
  EXPECT_EQ(
      call_json("GET", "/v1/sessions/sl-walk", nullptr, 200, "alice-key-0123456789")["batches"], 4);
}

// Ids longer than a pedonav id, or with characters it does not allow, keep a readable start and a
// hash of the whole id: two recordings that share their first 64 characters stay two sessions.
TEST_F(PushTest, LongOrUnusualAppIdsMapToDistinctReachableSessions) {
  const std::string token = new_token();
  const std::string shared(70, 'r');
  const json first = json::parse(push(token, still_message(shared + "-1", 0)).body);
  const Response second_response = push(token, still_message(shared + "-2", 0, 100));
  ASSERT_EQ(second_response.status, 200) << second_response.body;
  const json second = json::parse(second_response.body);
  EXPECT_NE(first["session_id"], second["session_id"]);
  EXPECT_TRUE(second["created"].get<bool>());
  EXPECT_FALSE(second["duplicate"].get<bool>());
  for (const json& ack : {first, second}) {
    const std::string id = ack["session_id"];
    EXPECT_LE(id.size(), 64U) << id;
    EXPECT_EQ(id.substr(0, 13), "sl-rrrrrrrrrr") << id;
    EXPECT_EQ(call_json("GET", "/v1/sessions/" + id, nullptr, 200, "alice-key-0123456789")["id"],
              id);
  }
  EXPECT_EQ(status(first["session_id"]), "ended");  // the device started the second one

  const json dotted = json::parse(push(token, still_message("a.b", 0, 200)).body);
  const json underscored = json::parse(push(token, still_message("a_b", 0, 300)).body);
  EXPECT_EQ(underscored["session_id"], "sl-a_b");
  EXPECT_NE(dotted["session_id"], underscored["session_id"]);
  EXPECT_EQ(dotted["session_id"].get<std::string>().substr(0, 7), "sl-a_b-");

  const std::string long_device(200, 'd');
  const json other_device =
      json::parse(push(token, still_message("x", 0, 400, long_device + "1")).body);
  const json another_device =
      json::parse(push(token, still_message("y", 0, 400, long_device + "2")).body);
  EXPECT_NE(call_json("GET", "/v1/sessions/" + other_device["session_id"].get<std::string>(),
                      nullptr, 200, "alice-key-0123456789")["device_id"],
            call_json("GET", "/v1/sessions/" + another_device["session_id"].get<std::string>(),
                      nullptr, 200, "alice-key-0123456789")["device_id"]);
  EXPECT_EQ(status(other_device["session_id"]), "active");  // another device's recording
}

// A message arriving while the idle end runs is either taken (and its recording stays open for a
// new timeout) or refused: never acknowledged and then its recording ended for the silence before.
// The idle end goes through many silent devices, so a message to the last of them arrives while
// it runs.
TEST_F(PushTest, AnIdleEndAndAnArrivingMessageAreSerialised) {
  const std::string token = new_token();
  constexpr int kDevices = 30;
  constexpr int kRounds = 3;
  int acknowledged_then_ended = 0;
  for (int round = 0; round < kRounds; ++round) {
    const auto session = [&](int device) {
      return "r" + std::to_string(round) + "-" + std::to_string(device);
    };
    for (int device = 0; device < kDevices; ++device) {
      ASSERT_EQ(
          push(token, still_message(session(device), 0, 0, "phone-" + session(device))).status,
          200);
    }
    push_idle_ms_ += 120'000;
    const int last = kDevices - 1;
    std::latch start(2);
    Response late;
    std::thread message([&] {
      start.arrive_and_wait();
      late = push(token, still_message(session(last), 1, 0, "phone-" + session(last)));
    });
    std::thread idle([&] {
      start.arrive_and_wait();
      push_->end_idle_sessions();
    });
    message.join();
    idle.join();
    ASSERT_TRUE(late.status == 200 || late.status == 499) << late.body;
    if (late.status == 200 && status("sl-" + session(last)) == "ended") ++acknowledged_then_ended;
    EXPECT_EQ(status("sl-" + session(0)), "ended");
    push_idle_ms_ += 120'000;
    push_->end_idle_sessions();
  }
  EXPECT_EQ(acknowledged_then_ended, 0) << "of " << kRounds << " rounds";
}

// A device's recordings are ordered by the app's sample times, not by arrival: a late message of
// the recording before, arriving after the current one began, does not end the current one.
TEST_F(PushTest, ALateMessageOfThePreviousRecordingLeavesTheCurrentOneOpen) {
  const std::string token = new_token();
  ASSERT_EQ(push(token, still_message("later", 0, 1000)).status, 200);
  const Response earlier = push(token, still_message("earlier", 5, 0));
  EXPECT_EQ(earlier.status, 499);
  EXPECT_NE(earlier.body.find("sl-earlier"), std::string::npos) << earlier.body;
  EXPECT_EQ(push(token, still_message("later", 1, 1000)).status, 200);
  EXPECT_EQ(status("sl-later"), "active");
  // A recording that started after the current one is the device's next: the current one ends.
  ASSERT_EQ(push(token, still_message("next", 0, 2000)).status, 200);
  EXPECT_EQ(status("sl-later"), "ended");
}

// The dashboard's reprocessing of a live recording: the PATCH keeps, and later messages go on into
// the session with its new settings.
TEST_F(PushTest, APatchedLiveRecordingTakesItsLaterMessages) {
  const std::string token = new_token();
  for (int id = 0; id < 3; ++id) ASSERT_EQ(push(token, still_message("live", id)).status, 200);
  call_json("PATCH", "/v1/sessions/sl-live", {{"settings", {{"step_length_m", 0.7}}}}, 200,
            "alice-key-0123456789");
  for (int id = 3; id < 6; ++id) {
    const Response later = push(token, still_message("live", id));
    ASSERT_EQ(later.status, 200) << id << ": " << later.body;
    EXPECT_FALSE(json::parse(later.body)["created"].get<bool>());
  }
  const json session =
      call_json("GET", "/v1/sessions/sl-live", nullptr, 200, "alice-key-0123456789");
  EXPECT_EQ(session["batches"], 6);
  EXPECT_EQ(session["settings"]["step_length_m"], 0.7);
}

// A restarted server knows the recordings left open: each ends once silent for the idle timeout,
// with the samples held for the other sensor processed, as POST /end would.
TEST_F(PushTest, RecordingsOpenAtARestartEndWhenSilent) {
  core::WalkScenario scenario = core::corridor_scenario();
  scenario.seed = 23;
  const auto readings =
      formats::testing::sensorlogger_readings(core::simulate_walk(scenario), /*ios=*/false);
  const std::vector<json> messages = formats::testing::sensorlogger_messages(readings, 1.0);
  const std::string token = new_token();
  core::Pipeline expected(core::settings_for(core::Mode::kDefault));
  for (const json& message : messages) {
    ASSERT_EQ(push(token, message).status, 200);
    expected.add(formats::parse_sensorlogger_message(message.dump(), formats::PushPlatform::kDetect)
                     .samples);
  }
  expected.finish();
  const std::string id = "sl-" + messages[0]["sessionId"].get<std::string>();
  reopen("alice:alice-key-0123456789,bob:bob-key-0123456789ab");
  push_idle_ms_ += 119'000;
  EXPECT_EQ(push_->end_idle_sessions(), 0U);
  push_idle_ms_ += 1'000;
  EXPECT_EQ(push_->end_idle_sessions(), 1U);
  EXPECT_EQ(status(id), "ended");
  const json summary =
      call_json("GET", "/v1/sessions/" + id + "/summary", nullptr, 200, "alice-key-0123456789");
  EXPECT_EQ(summary["step_mode"]["steps"].get<std::uint64_t>(), expected.summary().steps);
  EXPECT_NEAR(summary["step_mode"]["distance_m"].get<double>(), expected.summary().distance_m,
              1e-9);
  reopen("alice:alice-key-0123456789,bob:bob-key-0123456789ab");
  push_idle_ms_ += 120'000;
  EXPECT_EQ(push_->end_idle_sessions(), 0U);  // ended: no longer open
}

}  // namespace
}  // namespace pedonav::api
