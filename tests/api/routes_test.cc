// The HTTP API's handlers, called without sockets, over a real SQLite file.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <regex>
#include <set>

#include "api/problem.h"
#include "formats/batch_codec.h"
#include "formats/csv_writer.h"
#include "formats/track_json.h"
#include "tests/api/service_fixture.h"

namespace pedonav::api {
namespace {

std::string to_text(const std::vector<std::uint8_t>& bytes) { return {bytes.begin(), bytes.end()}; }

// The simulated walker strides 0.75 m: a user who calibrated gives that length, so the distance
// can be checked against the corridor's 66 m (the default Weinberg model's is its own estimate).
nlohmann::json corridor_settings() {
  return {{"settings", {{"calibration", {{"preset", "saleh2012"}}}, {"step_length_m", 0.75}}}};
}

TEST_F(ServiceTest, CreatesGetsListsAndDeletesSessions) {
  const std::string first = create({{"device_id", "pixel"}, {"name", "corridor"}});
  const std::string second = create();
  const nlohmann::json session = call_json("GET", "/v1/sessions/" + first);
  EXPECT_EQ(session["device_id"], "pixel");
  EXPECT_EQ(session["status"], "active");
  EXPECT_EQ(session["summary"]["steps"], 0);
  EXPECT_EQ(session["settings"]["step_length_m"], 0.75);

  const nlohmann::json page = call_json("GET", "/v1/sessions?limit=1");
  ASSERT_EQ(page["sessions"].size(), 1u);
  ASSERT_TRUE(page["next_cursor"].is_string());
  const nlohmann::json rest =
      call_json("GET", "/v1/sessions?limit=1&cursor=" + page["next_cursor"].get<std::string>());
  ASSERT_EQ(rest["sessions"].size(), 1u);
  EXPECT_NE(rest["sessions"][0]["id"], page["sessions"][0]["id"]);
  EXPECT_TRUE(rest["next_cursor"].is_null());

  EXPECT_EQ(call("DELETE", "/v1/sessions/" + first).status, 204);
  EXPECT_EQ(call("GET", "/v1/sessions/" + first).status, 404);
  EXPECT_EQ(call("DELETE", "/v1/sessions/" + first).status, 404);
  EXPECT_EQ(call_json("GET", "/v1/sessions")["sessions"].size(), 1u);
  EXPECT_EQ(second.size(), 16u);
}

TEST_F(ServiceTest, PutCreatesOnceAndReturnsTheSameSessionAgain) {
  const nlohmann::json created =
      call_json("PUT", "/v1/sessions/phone-42-walk", {{"device_id", "d"}}, 201);
  const nlohmann::json again = call_json("PUT", "/v1/sessions/phone-42-walk", {{"device_id", "d"}});
  EXPECT_EQ(created["id"], "phone-42-walk");
  EXPECT_EQ(again["created_at_ms"], created["created_at_ms"]);
  EXPECT_EQ(call("PUT", "/v1/sessions/bad%20id").status, 404);  // not a session path
  // Another body for the same id is not silently ignored.
  for (const std::string body : {R"({"device_id": "e"})", R"({"device_id": "d", "name": "x"})",
                                 R"({"device_id": "d", "settings": {"mode": "paper"}})", "{}"}) {
    const Response other = call("PUT", "/v1/sessions/phone-42-walk", body);
    EXPECT_EQ(other.status, 409) << body;
    EXPECT_NE(other.body.find("exists with another"), std::string::npos) << other.body;
  }
  EXPECT_EQ(call_json("GET", "/v1/sessions/phone-42-walk")["device_id"], "d");
}

// The same batches as JSON, MessagePack and CBOR: the same acknowledgements, steps and trajectory,
// every double bit for bit; a malformed binary body is a 400 like malformed JSON.
TEST_F(ServiceTest, MessagePackAndCborBatchesAreProcessedLikeTheSameJson) {
  const core::SimulatedWalk walk = core::simulate_walk(core::corridor_scenario());
  const std::vector<std::string> types = {"application/json", "application/msgpack",
                                          "application/cbor"};
  std::vector<std::string> ids;
  std::vector<std::string> acks(types.size());
  for (std::size_t t = 0; t < types.size(); ++t) {
    ids.push_back(create());
    for (const nlohmann::json& batch : one_second_batches(walk)) {
      std::string body = batch.dump();
      if (t == 1) body = to_text(nlohmann::json::to_msgpack(batch));
      if (t == 2) body = to_text(nlohmann::json::to_cbor(batch));
      const Response ack = call("POST", "/v1/sessions/" + ids[t] + "/batches", body, "", types[t]);
      ASSERT_EQ(ack.status, 200) << types[t] << ": " << ack.body;
      acks[t] += ack.body;
    }
  }
  for (std::size_t t = 1; t < types.size(); ++t) {
    EXPECT_EQ(acks[t], acks[0]) << types[t];
    for (const std::string page : {"/steps?limit=10000", "/trajectory", "/track"}) {
      const auto without_id = [this, &page](const std::string& id) {
        nlohmann::json body = nlohmann::json::parse(call("GET", "/v1/sessions/" + id + page).body);
        body.erase("session_id");
        return body.dump();
      };
      EXPECT_EQ(without_id(ids[t]), without_id(ids[0])) << types[t] << page;
    }
  }
  EXPECT_GT(call_json("GET", "/v1/sessions/" + ids[1] + "/steps?limit=10000")["steps"].size(), 80u);

  const std::string truncated = to_text(nlohmann::json::to_msgpack(one_second_batches(walk)[0]));
  const Response malformed =
      call("POST", "/v1/sessions/" + ids[1] + "/batches", truncated.substr(0, truncated.size() / 2),
           "", "application/msgpack");
  EXPECT_EQ(malformed.status, 400);
  EXPECT_EQ(malformed.content_type, "application/problem+json");
  EXPECT_NE(malformed.body.find("malformed MessagePack"), std::string::npos) << malformed.body;
  EXPECT_EQ(call("POST", "/v1/sessions/" + ids[1] + "/batches", "x", "", "text/plain").status, 415);
}

TEST_F(ServiceTest, StreamedCorridorIsUpToDateAfterEveryBatch) {
  const core::SimulatedWalk walk = core::simulate_walk(core::corridor_scenario());
  const std::string id = create(corridor_settings());
  std::int64_t previous_steps = 0;
  for (const nlohmann::json& batch : one_second_batches(walk)) {
    const nlohmann::json ack = call_json("POST", "/v1/sessions/" + id + "/batches", batch);
    EXPECT_FALSE(ack["duplicate"].get<bool>());
    EXPECT_GE(ack["steps"].get<std::int64_t>(), previous_steps);
    previous_steps = ack["steps"].get<std::int64_t>();
    // The stored steps match the acknowledgement at every point.
    EXPECT_EQ(call_json("GET", "/v1/sessions/" + id + "/steps?limit=10000")["steps"].size(),
              ack["steps"].get<std::size_t>());
  }
  EXPECT_GE(previous_steps, 85);
  const nlohmann::json ended = call_json("POST", "/v1/sessions/" + id + "/end");
  EXPECT_EQ(ended["status"], "ended");
  EXPECT_EQ(ended["summary"]["warnings"], nlohmann::json::array());
  EXPECT_NEAR(ended["summary"]["steps"].get<double>(), 88.0, 1.0);
  const nlohmann::json summary = call_json("GET", "/v1/sessions/" + id + "/summary");
  EXPECT_NEAR(summary["step_mode"]["distance_m"].get<double>(), 66.0, 0.02 * 66.0);
  EXPECT_GT(summary["ins"]["speed_mps"].get<double>(), 0.0);
  EXPECT_EQ(call("POST", "/v1/sessions/" + id + "/batches", R"({"seq": 999})").status, 409);
}

// A live session converts nothing, but says when its first seconds contradict the units batches
// promise: in the acknowledgement from then on, and in the session, also after a restart.
TEST_F(ServiceTest, BatchesWhoseUnitsContradictThePromiseGetAWarning) {
  core::SimulatedWalk linear = core::simulate_walk(core::corridor_scenario());
  linear.accelerometer = linear.linear_accelerometer;
  core::SimulatedWalk in_g = core::simulate_walk(core::corridor_scenario());
  for (core::Sample& sample : in_g.accelerometer) sample.value /= 9.80665;

  const auto stream = [&](const core::SimulatedWalk& walk) {
    const std::string id = create(corridor_settings());
    const std::vector<nlohmann::json> batches = one_second_batches(walk);
    const nlohmann::json first = call_json("POST", "/v1/sessions/" + id + "/batches", batches[0]);
    EXPECT_EQ(first["warnings"], nlohmann::json::array());  // one second is too little to tell
    nlohmann::json ack;
    for (std::size_t i = 1; i < 4; ++i) {
      ack = call_json("POST", "/v1/sessions/" + id + "/batches", batches[i]);
    }
    EXPECT_EQ(ack["warnings"].size(), 1u) << ack.dump();
    return std::pair{id, ack["warnings"].empty() ? std::string() : ack["warnings"][0].dump()};
  };
  const auto [linear_id, linear_warning] = stream(linear);
  EXPECT_NE(linear_warning.find("linear acceleration with gravity removed"), std::string::npos)
      << linear_warning;
  const auto [in_g_id, in_g_warning] = stream(in_g);
  EXPECT_NE(in_g_warning.find("look like g"), std::string::npos) << in_g_warning;

  reopen("");
  const nlohmann::json session = call_json("GET", "/v1/sessions/" + linear_id);
  ASSERT_EQ(session["summary"]["warnings"].size(), 1u);
  EXPECT_EQ(session["summary"]["warnings"][0].dump(), linear_warning);
}

TEST_F(ServiceTest, RetriedBatchIsAcknowledgedAgainAndAppliedOnce) {
  const core::SimulatedWalk walk = core::simulate_walk(core::corridor_scenario());
  const std::string id = create();
  const std::vector<nlohmann::json> batches = one_second_batches(walk);
  call_json("POST", "/v1/sessions/" + id + "/batches", batches[0]);
  const Response written = call("POST", "/v1/sessions/" + id + "/batches", batches[1].dump());
  // Written directly (api/upload_handlers.cc), the text is nlohmann's own dump of the document.
  EXPECT_EQ(written.body, nlohmann::json::parse(written.body).dump());
  const nlohmann::json first = nlohmann::json::parse(written.body);
  const nlohmann::json retry = call_json("POST", "/v1/sessions/" + id + "/batches", batches[1]);
  EXPECT_TRUE(retry["duplicate"].get<bool>());
  // The same shape as the first acknowledgement: the session as it stands, nothing new accepted.
  for (const auto& [key, value] : first.items()) EXPECT_TRUE(retry.contains(key)) << key;
  EXPECT_EQ(retry.size(), first.size());
  EXPECT_EQ(retry["accepted_samples"], 0);
  EXPECT_EQ(retry["new_steps"], 0);
  EXPECT_EQ(retry["steps"], first["steps"]);
  EXPECT_EQ(retry["position_m"], first["position_m"]);
  const nlohmann::json session = call_json("GET", "/v1/sessions/" + id);
  EXPECT_EQ(session["batches"], 2);
  EXPECT_EQ(session["samples"].get<std::size_t>(),
            batches[0]["accelerometer"].size() + batches[0]["gyroscope"].size() +
                batches[1]["accelerometer"].size() + batches[1]["gyroscope"].size());
}

TEST_F(ServiceTest, GapIsReportedAndFillingItGivesTheInOrderResult) {
  const core::SimulatedWalk walk = core::simulate_walk(core::corridor_scenario());
  const std::vector<nlohmann::json> batches = one_second_batches(walk);
  const std::string in_order = create();
  const std::string with_gap = create();
  for (const nlohmann::json& batch : batches) {
    call_json("POST", "/v1/sessions/" + in_order + "/batches", batch);
  }
  for (std::size_t i = 0; i < batches.size(); ++i) {
    if (i == 5) continue;
    call_json("POST", "/v1/sessions/" + with_gap + "/batches", batches[i]);
  }
  EXPECT_EQ(call_json("GET", "/v1/sessions/" + with_gap)["missing_seqs"], nlohmann::json({5}));
  const nlohmann::json ack = call_json("POST", "/v1/sessions/" + with_gap + "/batches", batches[5]);
  EXPECT_EQ(ack["missing_count"], 0);
  const nlohmann::json a = call_json("GET", "/v1/sessions/" + in_order + "/steps?limit=10000");
  const nlohmann::json b = call_json("GET", "/v1/sessions/" + with_gap + "/steps?limit=10000");
  EXPECT_EQ(a["steps"], b["steps"]);
  EXPECT_GT(a["steps"].size(), 80u);
}

TEST_F(ServiceTest, StepsAndTrajectoryPageWithSince) {
  const core::SimulatedWalk walk = core::simulate_walk(core::corridor_scenario());
  const std::string id = create();
  for (const nlohmann::json& batch : one_second_batches(walk)) {
    call_json("POST", "/v1/sessions/" + id + "/batches", batch);
  }
  const nlohmann::json first = call_json("GET", "/v1/sessions/" + id + "/steps?limit=30");
  ASSERT_EQ(first["steps"].size(), 30u);
  EXPECT_TRUE(first["more"].get<bool>());
  const nlohmann::json next =
      call_json("GET", "/v1/sessions/" + id + "/trajectory?since=" + first["next_since"].dump());
  EXPECT_EQ(next["points"][0]["index"], 30);
  EXPECT_FALSE(next["more"].get<bool>());
  const Response csv = call("GET", "/v1/sessions/" + id + "/trajectory?format=csv");
  EXPECT_EQ(csv.content_type, "text/csv");
  EXPECT_EQ(std::count(csv.body.begin(), csv.body.end(), '\n'),
            static_cast<std::ptrdiff_t>(first["steps"].size() + next["points"].size() + 1));
  // The columns of `pedonav process --trajectory`; t in seconds, exact to the nanosecond.
  EXPECT_TRUE(csv.body.starts_with("index,t_s,x_m,y_m,heading_rad,length_m\n0,")) << csv.body;
  const std::int64_t t_ns = first["steps"][0]["t_ns"].get<std::int64_t>();
  const std::string fraction = std::to_string(t_ns % 1'000'000'000);
  const std::string t_s =
      std::to_string(t_ns / 1'000'000'000) + "." + std::string(9 - fraction.size(), '0') + fraction;
  EXPECT_EQ(csv.body.substr(csv.body.find('\n') + 3, t_s.size() + 1), t_s + ",") << csv.body;
  const nlohmann::json track = call_json("GET", "/v1/sessions/" + id + "/track");
  EXPECT_GT(track["points"].size(), 400u);
}

// The trajectory's points as the steps route gives them: index, time, position, heading.
nlohmann::json points_of_steps(const nlohmann::json& steps_page) {
  nlohmann::json points = nlohmann::json::array();
  for (const nlohmann::json& step : steps_page["steps"]) {
    points.push_back({{"index", step["index"]},
                      {"t_ns", step["t_ns"]},
                      {"position_m", step["position_m"]},
                      {"heading_rad", step["heading_rad"]}});
  }
  return points;
}

// A session in memory keeps its trajectory's points written once (the pages are copies of that
// text): they must follow its steps as batches arrive, when a late batch recomputes the session,
// when it is reprocessed and when it is read back from the store after a restart.
TEST_F(ServiceTest, TrajectoryPagesFollowTheStepsThroughGapsReprocessingAndRestart) {
  const core::SimulatedWalk walk = core::simulate_walk(core::corridor_scenario());
  const std::vector<nlohmann::json> batches = one_second_batches(walk);
  const std::string id = create();
  const std::string path = "/v1/sessions/" + id;
  const auto expect_pages_match_steps = [&](const std::string& when) {
    const nlohmann::json all = call_json("GET", path + "/trajectory");
    EXPECT_EQ(all["points"], points_of_steps(call_json("GET", path + "/steps?limit=10000")))
        << when;
    const nlohmann::json page = call_json("GET", path + "/trajectory?since=7&limit=5");
    EXPECT_EQ(page["points"], points_of_steps(call_json("GET", path + "/steps?since=7&limit=5")))
        << when;
    EXPECT_EQ(page["more"], all["points"].size() > 12) << when;
    return all["points"];
  };
  for (std::size_t i = 0; i < batches.size(); ++i) {
    if (i == 5) continue;
    call_json("POST", path + "/batches", batches[i]);
    expect_pages_match_steps("after batch " + std::to_string(i));
  }
  call_json("POST", path + "/batches", batches[5]);  // fills the gap: recomputed from the start
  const nlohmann::json in_order = expect_pages_match_steps("after the gap was filled");
  ASSERT_GT(in_order.size(), 80u);
  call_json("PATCH", path, {{"settings", {{"step_length_m", 0.6}}}});
  const nlohmann::json reprocessed = expect_pages_match_steps("after reprocessing");
  EXPECT_NE(reprocessed[40]["position_m"], in_order[40]["position_m"]);
  reopen("");
  EXPECT_EQ(expect_pages_match_steps("from the store"), reprocessed);
  call_json("POST", path + "/batches", batches[0]);  // a retry: loads the session into memory
  EXPECT_EQ(expect_pages_match_steps("loaded again"), reprocessed);
  EXPECT_EQ(call_json("GET", path + "/trajectory?since=100000")["points"], nlohmann::json::array());
}

// `more` says whether another page exists: not for a page that is exactly full, and a page of
// nothing (limit=0, which a client following `more` would request forever) is refused.
TEST_F(ServiceTest, AnExactlyFullPageHasNoMoreAndLimitZeroIsRefused) {
  const core::SimulatedWalk walk = core::simulate_walk(core::corridor_scenario());
  const std::string id = create();
  for (const nlohmann::json& batch : one_second_batches(walk)) {
    call_json("POST", "/v1/sessions/" + id + "/batches", batch);
  }
  const std::size_t steps = call_json("GET", "/v1/sessions/" + id + "/steps")["steps"].size();
  const std::size_t points = call_json("GET", "/v1/sessions/" + id + "/track")["points"].size();
  ASSERT_GT(steps, 10u);
  const std::string exact = "?limit=" + std::to_string(steps);
  EXPECT_FALSE(call_json("GET", "/v1/sessions/" + id + "/steps" + exact)["more"].get<bool>());
  EXPECT_FALSE(call_json("GET", "/v1/sessions/" + id + "/trajectory" + exact)["more"].get<bool>());
  const nlohmann::json track =
      call_json("GET", "/v1/sessions/" + id + "/track?limit=" + std::to_string(points));
  EXPECT_EQ(track["points"].size(), points);
  EXPECT_FALSE(track["more"].get<bool>());
  const std::string short_page = "?limit=" + std::to_string(steps - 1);
  EXPECT_TRUE(call_json("GET", "/v1/sessions/" + id + "/steps" + short_page)["more"].get<bool>());
  for (const std::string resource : {"steps", "trajectory", "track"}) {
    EXPECT_EQ(call("GET", "/v1/sessions/" + id + "/" + resource + "?limit=0").status, 400)
        << resource;
  }
}

TEST_F(ServiceTest, GeoJsonNeedsAnAnchorAndStartsThere) {
  const std::string plain = create();
  EXPECT_EQ(call("GET", "/v1/sessions/" + plain + "/trajectory?format=geojson").status, 409);
  nlohmann::json settings = corridor_settings();
  settings["settings"]["anchor"] = {{"lat_deg", 47.0}, {"lon_deg", 8.0}, {"heading_deg", 90.0}};
  const std::string anchored = create(settings);
  const core::SimulatedWalk walk = core::simulate_walk(core::corridor_scenario());
  for (const nlohmann::json& batch : one_second_batches(walk)) {
    call_json("POST", "/v1/sessions/" + anchored + "/batches", batch);
  }
  const Response response = call("GET", "/v1/sessions/" + anchored + "/trajectory?format=geojson");
  ASSERT_EQ(response.status, 200);
  EXPECT_EQ(response.content_type, "application/geo+json");
  const nlohmann::json geo = nlohmann::json::parse(response.body);
  const nlohmann::json& line = geo["features"][0]["geometry"]["coordinates"];
  EXPECT_EQ(line[0], nlohmann::json({8.0, 47.0}));
  // Heading 90°: walking east, ~65 m ≈ 0.00086° of longitude at 47° N, latitude unchanged.
  EXPECT_NEAR(line.back()[0].get<double>() - 8.0,
              65.0 / (6371008.8 * std::cos(47.0 * M_PI / 180)) * 180 / M_PI, 2e-5);
  EXPECT_NEAR(line.back()[1].get<double>(), 47.0, 2e-5);
}

// Each bad batch: the status, a problem body with the pointer, and nothing stored.
TEST_F(ServiceTest, BadBatchesAreRejectedWithThePointerAndChangeNothing) {
  const std::string id = create();
  call_json("POST", "/v1/sessions/" + id + "/batches",
            {{"seq", 0}, {"accelerometer", {{1000, 0.0, 0.0, 9.8}, {2000, 0.0, 0.0, 9.8}}}});
  const nlohmann::json before = call_json("GET", "/v1/sessions/" + id);
  struct Case {
    std::string body;
    int status;
    std::string pointer;
  };
  const std::vector<Case> cases = {
      {"{\"seq\": 1, \"accelerometer\": [[3000, 0, 0", 400, ""},
      {R"({"seq": 1, "accelerometer": [[3000, 0, "x", 9.8]]})", 422, "/accelerometer/0/2"},
      {R"({"seq": 1, "accelerometer": [[3000.5, 0, 0, 9.8]]})", 422, "/accelerometer/0/0"},
      {R"({"seq": 1, "accelerometer": [[3000, 0, 0]]})", 422, "/accelerometer/0"},
      {R"({"accelerometer": [[3000, 0, 0, 9.8]]})", 422, "/seq"},
      {R"({"seq": -1, "accelerometer": []})", 422, "/seq"},
      {R"({"seq": 1, "barometer": [[3000, 1, 1, 1]]})", 422, "/barometer"},
      {R"({"seq": 1, "accelerometer": [[5000, 0, 0, 9.8], [4000, 0, 0, 9.8]]})", 422,
       "/accelerometer/1/0"},
      {R"({"seq": 1, "accelerometer": [[1500, 0, 0, 9.8]]})", 422, "/accelerometer/0/0"},
      {R"({"seq": 1, "accelerometer": [[3000, 0, 0, 1e999]]})", 400, ""},
      {R"([1, 2, 3])", 422, ""},
      {"", 400, ""},
  };
  for (const Case& bad : cases) {
    const Response response = call("POST", "/v1/sessions/" + id + "/batches", bad.body);
    EXPECT_EQ(response.status, bad.status) << bad.body << " → " << response.body;
    EXPECT_EQ(response.content_type, "application/problem+json") << bad.body;
    const nlohmann::json problem = nlohmann::json::parse(response.body);
    EXPECT_EQ(problem["status"], bad.status);
    EXPECT_FALSE(problem["detail"].get<std::string>().empty());
    if (!bad.pointer.empty()) {
      EXPECT_EQ(problem["pointer"], bad.pointer) << bad.body;
    }
  }
  EXPECT_EQ(call_json("GET", "/v1/sessions/" + id), before);
}

TEST_F(ServiceTest, BatchesBeyondTheSampleLimitAre413) {
  limits_.max_samples_per_batch = 3;
  reopen("");
  const std::string id = create();
  const Response response = call(
      "POST", "/v1/sessions/" + id + "/batches",
      R"({"seq": 0, "accelerometer": [[1,0,0,9.8],[2,0,0,9.8]], "gyroscope": [[1,0,0,0],[2,0,0,0]]})");
  EXPECT_EQ(response.status, 413);
  EXPECT_EQ(nlohmann::json::parse(response.body)["pointer"], "/gyroscope");
  EXPECT_EQ(call_json("GET", "/v1/sessions/" + id)["batches"], 0);
}

TEST_F(ServiceTest, UnknownRoutesAndMethodsAreProblems) {
  EXPECT_EQ(call("GET", "/v1/nothing").status, 404);
  const Response response = call("POST", "/v1/sessions/abc/summary");
  EXPECT_EQ(response.status, 405);
  EXPECT_EQ(call("GET", "/v1/sessions/missing/steps").status, 404);
  EXPECT_EQ(call("GET", "/v1/sessions?limit=abc").status, 400);
}

TEST_F(ServiceTest, KeysScopeSessionsToTheirOwner) {
  open("alice:aaaaaaaaaaaaaaaaaaaa\nbob:bbbbbbbbbbbbbbbbbbbb");
  EXPECT_EQ(call("GET", "/v1/sessions").status, 401);
  EXPECT_EQ(call("GET", "/v1/sessions", "", "wrongwrongwrongwrong").status, 401);
  const std::string id = create(nlohmann::json::object(), "aaaaaaaaaaaaaaaaaaaa");
  EXPECT_EQ(call("GET", "/v1/sessions/" + id, "", "aaaaaaaaaaaaaaaaaaaa").status, 200);
  EXPECT_EQ(call("GET", "/v1/sessions/" + id, "", "bbbbbbbbbbbbbbbbbbbb").status, 404);
  EXPECT_EQ(call("POST", "/v1/sessions/" + id + "/batches", R"({"seq": 0})", "bbbbbbbbbbbbbbbbbbbb")
                .status,
            404);
  EXPECT_EQ(call("DELETE", "/v1/sessions/" + id, "", "bbbbbbbbbbbbbbbbbbbb").status, 404);
  EXPECT_TRUE(
      call_json("GET", "/v1/sessions", nullptr, 200, "bbbbbbbbbbbbbbbbbbbb")["sessions"].empty());
  EXPECT_EQ(call("GET", "/livez").status, 200);  // health needs no key
}

// Every route of the OpenAPI document that names a resource, called with another key's id, answers
// exactly as with an id nobody has (status and body, the id itself aside), so a key learns nothing
// of another's sessions, devices or tokens. Routes that create what they name (PUT) run last: they
// give the other key its own resource of that id, as they would for an unused one.
TEST_F(ServiceTest, AnotherKeysIdAnswersAsAnUnknownIdOnEveryRoute) {
  const std::string alice = "alice-key-0123456789";
  const std::string bob = "bob-key-0123456789ab";
  open("alice:" + alice + "\nbob:" + bob);
  const core::SimulatedWalk walk = core::simulate_walk(core::corridor_scenario());
  const std::vector<nlohmann::json> batches = one_second_batches(walk);
  call_json("PUT", "/v1/sessions/walk-1", {{"device_id", "phone-1"}}, 201, alice);
  for (std::size_t i = 0; i < 10; ++i) {
    call_json("POST", "/v1/sessions/walk-1/batches", batches[i], 200, alice);
  }
  call_json("POST", "/v1/sessions/walk-1/step-length", {{"distance_m", 12.0}, {"store", true}}, 200,
            alice);
  const std::string token_id =
      call_json("POST", "/v1/push-tokens", {{"app", "sensorlogger"}}, 201, alice)["id"];
  // Alice's ids, and ids nobody has, by path parameter.
  const std::map<std::string, std::pair<std::string, std::string>> ids = {
      {"{session_id}", {"walk-1", "none-1"}},
      {"{device_id}", {"phone-1", "none-1"}},
      {"{token_id}", {token_id, "pt_0000000000000000"}}};

  nlohmann::json calibration = {{"accelerometer", {{"scale", {1, 1, 1}}, {"bias", {0, 0, 0}}}},
                                {"gyroscope", {{"scale", {1, 1, 1}}, {"bias", {0, 0, 0}}}}};
  const std::map<std::string, std::string> bodies = {
      {"PUT /v1/sessions/{session_id}", R"({"device_id": "phone-1"})"},
      {"PATCH /v1/sessions/{session_id}", R"({"settings": {"step_length_m": 0.7}})"},
      {"POST /v1/sessions/{session_id}/batches", batches[10].dump()},
      {"POST /v1/sessions/{session_id}/step-length", R"({"distance_m": 12})"},
      {"PUT /v1/devices/{device_id}/calibration", calibration.dump()},
      {"POST /v1/devices/{device_id}/calibration/estimate",
       nlohmann::json(
           {{"accelerometer", batches[0]["accelerometer"]}, {"gyroscope", batches[0]["gyroscope"]}})
           .dump()}};

  std::vector<std::pair<std::string, std::string>> routes;  // method, path template
  const nlohmann::json document = nlohmann::json::parse(openapi_document());
  for (const auto& [path, operations] : document["paths"].items()) {
    if (path.find('{') == std::string::npos || path.starts_with("/v1/push/")) continue;  // the
    // push route takes no key: its token is the credential (tests/api/push_test.cc)
    for (const auto& [method, operation] : operations.items()) {
      if (method == "parameters") continue;  // shared by the operations, not one
      std::string upper = method;
      for (char& c : upper) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
      routes.emplace_back(upper, path);
    }
  }
  std::stable_partition(routes.begin(), routes.end(),
                        [](const auto& route) { return route.first != "PUT"; });
  ASSERT_EQ(routes.size(), 19u);  // a new route: give it a body above if it takes one

  for (const auto& [method, path] : routes) {
    std::string theirs = path;
    std::string unknown = path;
    std::string shown_theirs, shown_unknown;
    for (const auto& [parameter, pair] : ids) {
      if (const std::size_t at = path.find(parameter); at != std::string::npos) {
        theirs.replace(theirs.find(parameter), parameter.size(), pair.first);
        unknown.replace(unknown.find(parameter), parameter.size(), pair.second);
        shown_theirs = pair.first;
        shown_unknown = pair.second;
      }
    }
    const auto found = bodies.find(method + " " + path);
    std::string body = found == bodies.end() ? "" : found->second;
    std::string type = "application/json";
    if (path.ends_with("/recording")) {  // a CSV upload, so the handler gets as far as the lookup
      theirs += "?format=csv";
      unknown += "?format=csv";
      body = "t,x,y,z\n0.00,0,0,9.8\n0.01,0,0,9.8\n0.02,0,0,9.8\n";
      type = "text/csv";
    }
    const Response as_theirs = call(method, theirs, body, bob, type);
    const Response as_unknown = call(method, unknown, body, bob, type);
    const auto normalised = [](std::string text, const std::string& id) {
      for (std::size_t at = text.find(id); at != std::string::npos; at = text.find(id, at)) {
        text.replace(at, id.size(), "ID");
      }
      return text;
    };
    EXPECT_EQ(as_theirs.status, as_unknown.status) << method << " " << path;
    EXPECT_EQ(normalised(as_theirs.body, shown_theirs), normalised(as_unknown.body, shown_unknown))
        << method << " " << path;
    // Every route but those that make or compute the caller's own (a PUT, a calibration estimate)
    // finds nothing.
    if (method != "PUT" && !path.ends_with("/estimate")) {
      EXPECT_EQ(as_theirs.status, 404) << method << " " << path << ": " << as_theirs.body;
    }
  }
  // Listing shows nothing of alice's either, and alice's session is untouched.
  EXPECT_TRUE(call_json("GET", "/v1/push-tokens", nullptr, 200, bob)["tokens"].empty());
  EXPECT_EQ(call_json("GET", "/v1/sessions/walk-1", nullptr, 200, alice)["batches"], 10);
}

TEST_F(ServiceTest, SessionsPerKeyAreLimited) {
  limits_.max_sessions_per_owner = 2;
  reopen("");
  create();
  create();
  const Response response = call("POST", "/v1/sessions", "{}");
  EXPECT_EQ(response.status, 413);
  EXPECT_EQ(call_json("GET", "/v1/sessions")["sessions"].size(), 2u);
}

TEST_F(ServiceTest, DefaultSessionsUseTheWeinbergModelAndReportItsMeanLength) {
  const core::SimulatedWalk walk = core::simulate_walk(core::corridor_scenario());
  const std::string id = create();
  for (const nlohmann::json& batch : one_second_batches(walk)) {
    call_json("POST", "/v1/sessions/" + id + "/batches", batch);
  }
  const nlohmann::json summary = call_json("GET", "/v1/sessions/" + id + "/summary");
  EXPECT_EQ(summary["step_length_model"], "weinberg");
  const double steps = summary["step_mode"]["steps"].get<double>();
  EXPECT_NEAR(summary["mean_step_length_m"].get<double>(),
              summary["step_mode"]["distance_m"].get<double>() / steps, 1e-9);
  // The resolved settings say everything that decided the result, the requested ones only what
  // was asked for.
  const nlohmann::json settings = call_json("GET", "/v1/sessions/" + id)["settings"];
  EXPECT_EQ(settings["mode"], "default");
  EXPECT_EQ(settings["step_length_model"], "weinberg");
  EXPECT_GT(settings["weinberg_k"].get<double>(), 0.0);
  EXPECT_TRUE(settings["anchor"].is_null());
  EXPECT_FALSE(settings["requested"].contains("step_length_m"));  // not asked for
  // Lengths follow each step's bounce, so they are not all the same.
  const nlohmann::json listed = call_json("GET", "/v1/sessions/" + id + "/steps?limit=10000");
  std::set<double> lengths;
  for (const nlohmann::json& step : listed["steps"]) lengths.insert(step["length_m"].get<double>());
  EXPECT_GT(lengths.size(), 10u);
}

TEST_F(ServiceTest, ResultsStoredByAnotherAlgorithmAreRecomputedWhenTheSessionLoads) {
  const core::SimulatedWalk walk = core::simulate_walk(core::corridor_scenario());
  const std::string id = create();
  const std::vector<nlohmann::json> batches = one_second_batches(walk);
  for (const nlohmann::json& batch : batches) {
    call_json("POST", "/v1/sessions/" + id + "/batches", batch);
  }
  const nlohmann::json expected = call_json("GET", "/v1/sessions/" + id + "/steps?limit=10000");
  // What an older build would have left: other steps and another summary for the same batches.
  const std::optional<storage::SessionRecord> record = store_->find_session("", id);
  ASSERT_TRUE(record.has_value());
  nlohmann::json old_summary = nlohmann::json::parse(record->summary_json);
  old_summary["steps"] = 3;
  store_->replace_results(id, record->settings_json,
                          {core::Step{.t_ns = 1, .index = 0, .length_m = 0.75},
                           core::Step{.t_ns = 2, .index = 1, .length_m = 0.75},
                           core::Step{.t_ns = 3, .index = 2, .length_m = 0.75}},
                          {}, old_summary.dump());
  reopen("");
  // Reads serve what is stored; the first write loads the session, which recomputes it before
  // its own steps are added (here a retried batch, which adds none).
  EXPECT_TRUE(call_json("POST", "/v1/sessions/" + id + "/batches", batches[0])["duplicate"]);
  const nlohmann::json steps = call_json("GET", "/v1/sessions/" + id + "/steps?limit=10000");
  EXPECT_EQ(steps["steps"], expected["steps"]);
  EXPECT_EQ(call_json("GET", "/v1/sessions/" + id)["summary"]["steps"], expected["steps"].size());
  EXPECT_GT(call_json("GET", "/v1/sessions/" + id + "/track")["points"].size(), 400u);
}

TEST_F(ServiceTest, ReprocessingWithAnotherStepLengthRescalesTheTrack) {
  const core::SimulatedWalk walk = core::simulate_walk(core::corridor_scenario());
  const std::string id = create({{"settings", {{"step_length_m", 0.75}}}});
  for (const nlohmann::json& batch : one_second_batches(walk)) {
    call_json("POST", "/v1/sessions/" + id + "/batches", batch);
  }
  const double before =
      call_json("GET", "/v1/sessions/" + id)["summary"]["distance_m"].get<double>();
  const nlohmann::json after =
      call_json("PATCH", "/v1/sessions/" + id, {{"settings", {{"step_length_m", 0.6}}}});
  EXPECT_NEAR(after["summary"]["distance_m"].get<double>(), before * 0.6 / 0.75, 1e-9);
  const nlohmann::json steps = call_json("GET", "/v1/sessions/" + id + "/steps?limit=1");
  EXPECT_EQ(steps["steps"][0]["length_m"], 0.6);
  EXPECT_EQ(call("PATCH", "/v1/sessions/" + id, R"({"settings": {"mode": "fast"}})").status, 422);
}

// PATCH merges (RFC 7396): a step length changes the step length and nothing else; null returns a
// field to its default.
TEST_F(ServiceTest, PatchMergesTheSettingsItNames) {
  const core::SimulatedWalk walk = core::simulate_walk(core::corridor_scenario());
  nlohmann::json settings = corridor_settings();
  settings["settings"]["anchor"] = {{"lat_deg", 47.0}, {"lon_deg", 8.0}, {"heading_deg", 90.0}};
  const std::string id = create(settings);
  for (const nlohmann::json& batch : one_second_batches(walk)) {
    call_json("POST", "/v1/sessions/" + id + "/batches", batch);
  }
  const nlohmann::json before = call_json("GET", "/v1/sessions/" + id)["settings"];
  const nlohmann::json after = call_json("PATCH", "/v1/sessions/" + id,
                                         {{"settings", {{"step_length_m", 0.7}}}})["settings"];
  EXPECT_EQ(after["requested"]["step_length_m"], 0.7);
  EXPECT_EQ(after["requested"]["anchor"], before["requested"]["anchor"]);
  EXPECT_EQ(after["requested"]["calibration"], before["requested"]["calibration"]);
  EXPECT_EQ(after["calibration"], before["calibration"]);
  EXPECT_EQ(call("GET", "/v1/sessions/" + id + "/trajectory?format=geojson").status, 200);

  call_json("PATCH", "/v1/sessions/" + id, {{"settings", {{"anchor", nullptr}}}});
  EXPECT_EQ(call("GET", "/v1/sessions/" + id + "/trajectory?format=geojson").status, 409);
  EXPECT_EQ(call_json("GET", "/v1/sessions/" + id)["settings"]["requested"]["step_length_m"], 0.7);
  EXPECT_EQ(call("PATCH", "/v1/sessions/" + id, R"({"settings": 3})").status, 422);
}

TEST_F(ServiceTest, StepLengthCalibrationIsUsedByTheDevicesNextSession) {
  const core::SimulatedWalk walk = core::simulate_walk(core::corridor_scenario());
  const std::string id = create({{"device_id", "phone-1"}});
  for (const nlohmann::json& batch : one_second_batches(walk)) {
    call_json("POST", "/v1/sessions/" + id + "/batches", batch);
  }
  call_json("POST", "/v1/sessions/" + id + "/end");
  const nlohmann::json calibration = call_json("POST", "/v1/sessions/" + id + "/step-length",
                                               {{"distance_m", 70.4}, {"store", true}});
  const double steps = calibration["steps"].get<double>();
  EXPECT_NEAR(calibration["step_length_m"].get<double>(), 70.4 / steps, 1e-12);
  EXPECT_TRUE(calibration["stored"].get<bool>());
  const std::string next = create({{"device_id", "phone-1"}});
  const nlohmann::json settings = call_json("GET", "/v1/sessions/" + next)["settings"];
  EXPECT_EQ(settings["step_length_source"], "device");
  EXPECT_NEAR(settings["step_length_m"].get<double>(), 70.4 / steps, 1e-12);
  EXPECT_EQ(call("POST", "/v1/sessions/" + next + "/step-length", R"({"distance_m": 10})").status,
            422);  // no steps yet
  EXPECT_EQ(call("POST", "/v1/sessions/" + id + "/step-length", R"({"distance_m": -1})").status,
            422);
}

// A device id given at session creation is one the device's URL can reach, or a 422 naming it.
TEST_F(ServiceTest, DeviceIdsAreValidatedAsTheirRouteMatchesThem) {
  const Response spaced = call("POST", "/v1/sessions", R"({"device_id": "Pixel 7 Pro"})");
  EXPECT_EQ(spaced.status, 422);
  EXPECT_EQ(nlohmann::json::parse(spaced.body)["pointer"], "/device_id");
  const std::string id = create({{"device_id", "Pixel_7-Pro.2:a"}});
  EXPECT_EQ(call_json("GET", "/v1/sessions/" + id)["device_id"], "Pixel_7-Pro.2:a");
  // The route matches it: the answer is the device's (no profile yet), not "no resource".
  const Response device = call("GET", "/v1/devices/Pixel_7-Pro.2:a");
  EXPECT_EQ(device.status, 404);
  EXPECT_NE(device.body.find("no profile for device Pixel_7-Pro.2:a"), std::string::npos)
      << device.body;
  EXPECT_EQ(call("POST", "/v1/sessions", R"({"device_id": 7})").status, 422);
}

TEST_F(ServiceTest, DeviceCalibrationIsEstimatedFromStillPositions) {
  // Six faces held still for 2 s each, with the paper's sensor errors: the estimate must recover
  // them and later sessions of the device use it.
  const core::Calibration truth = core::saleh2012_calibration();
  const std::vector<Eigen::Vector3d> faces = {Eigen::Vector3d::UnitX(), -Eigen::Vector3d::UnitX(),
                                              Eigen::Vector3d::UnitY(), -Eigen::Vector3d::UnitY(),
                                              Eigen::Vector3d::UnitZ(), -Eigen::Vector3d::UnitZ()};
  nlohmann::json body = {{"accelerometer", nlohmann::json::array()},
                         {"gyroscope", nlohmann::json::array()}};
  std::int64_t t_ns = 0;
  for (const Eigen::Vector3d& face : faces) {
    for (int i = 0; i < 200; ++i, t_ns += 10'000'000) {
      const Eigen::Vector3d accel = core::distort(truth.accelerometer, 9.80665 * face);
      const Eigen::Vector3d gyro = core::distort(truth.gyroscope, Eigen::Vector3d::Zero());
      body["accelerometer"].push_back({t_ns, accel.x(), accel.y(), accel.z()});
      body["gyroscope"].push_back({t_ns, gyro.x(), gyro.y(), gyro.z()});
    }
    // Turning the phone over: a shake between positions.
    for (int i = 0; i < 100; ++i, t_ns += 10'000'000) {
      body["accelerometer"].push_back({t_ns, 3.0 * std::sin(i), 5.0, 5.0 * std::cos(i)});
    }
  }
  // Without ?store=true the estimate is only shown.
  EXPECT_FALSE(
      call_json("POST", "/v1/devices/phone-2/calibration/estimate", body)["stored"].get<bool>());
  EXPECT_EQ(call("GET", "/v1/devices/phone-2").status, 404);
  const nlohmann::json estimate =
      call_json("POST", "/v1/devices/phone-2/calibration/estimate?store=true", body);
  EXPECT_TRUE(estimate["stored"].get<bool>());
  EXPECT_EQ(estimate["still_segments"].size(), 6u);
  ASSERT_TRUE(estimate["accelerometer_estimated"].get<bool>());
  for (std::size_t axis = 0; axis < 3; ++axis) {
    const auto i = static_cast<Eigen::Index>(axis);
    EXPECT_NEAR(estimate["calibration"]["accelerometer"]["scale"][axis].get<double>(),
                truth.accelerometer.scale(i), 1e-3);
    EXPECT_NEAR(estimate["calibration"]["accelerometer"]["bias"][axis].get<double>(),
                truth.accelerometer.bias(i), 5e-3);
    EXPECT_NEAR(estimate["calibration"]["gyroscope"]["bias"][axis].get<double>(),
                truth.gyroscope.bias(i), 1e-9);
  }
  const std::string session = create({{"device_id", "phone-2"}});
  EXPECT_EQ(call_json("GET", "/v1/sessions/" + session)["settings"]["calibration_source"],
            "device");
  EXPECT_EQ(call_json("GET", "/v1/devices/phone-2")["device_id"], "phone-2");

  // A later still recording in one orientation gives the gyroscope bias only: stored, it keeps the
  // device's accelerometer K and b instead of resetting them to identity.
  const nlohmann::json stored_accel =
      call_json("GET", "/v1/devices/phone-2")["calibration"]["accelerometer"];
  nlohmann::json flat = {{"accelerometer", nlohmann::json::array()},
                         {"gyroscope", nlohmann::json::array()}};
  for (int i = 0; i < 300; ++i, t_ns += 10'000'000) {
    const Eigen::Vector3d accel =
        core::distort(truth.accelerometer, 9.80665 * Eigen::Vector3d::UnitZ());
    flat["accelerometer"].push_back({t_ns, accel.x(), accel.y(), accel.z()});
    flat["gyroscope"].push_back({t_ns, 0.01, -0.02, 0.03});
  }
  const nlohmann::json one_face =
      call_json("POST", "/v1/devices/phone-2/calibration/estimate?store=true", flat);
  EXPECT_FALSE(one_face["accelerometer_estimated"].get<bool>());
  const nlohmann::json kept = call_json("GET", "/v1/devices/phone-2")["calibration"];
  EXPECT_EQ(kept["accelerometer"], stored_accel);
  EXPECT_NEAR(kept["gyroscope"]["bias"][2].get<double>(), 0.03, 1e-12);
  EXPECT_EQ(call("POST", "/v1/devices/phone-2/calibration/estimate?store=yes", flat.dump()).status,
            400);
  EXPECT_EQ(call("POST", "/v1/devices/phone-3/calibration/estimate",
                 R"({"accelerometer": [[0, 1, 2, 3]]})")
                .status,
            422);
}

TEST_F(ServiceTest, UploadedTwoFileRecordingIsProcessedAndEnded) {
  const core::SimulatedWalk walk = core::simulate_walk(core::corridor_scenario());
  std::ostringstream accel;
  std::ostringstream gyro;
  formats::write_csv_stream(accel, walk.accelerometer);
  formats::write_csv_stream(gyro, walk.gyroscope);
  const std::string id = create(corridor_settings());
  Request request;
  request.method = "POST";
  request.path = "/v1/sessions/" + id + "/recording";
  request.content_type = "multipart/form-data";
  add_uploaded_file(request, "accelerometer", accel.str());
  add_uploaded_file(request, "gyroscope", gyro.str());
  const Response response = handle(request);
  ASSERT_EQ(response.status, 200) << response.body;
  const nlohmann::json session = nlohmann::json::parse(response.body);
  EXPECT_EQ(session["status"], "ended");
  EXPECT_NEAR(session["summary"]["steps"].get<double>(), 88.0, 1.0);
  EXPECT_EQ(handle(request).status, 409);  // a second upload into the same session

  request.files.clear();
  add_uploaded_file(request, "accelerometer", "t,x,y,z\n0,0,0,9.8\n0.01,0,oops,9.8\n");
  request.path = "/v1/sessions/" + create() + "/recording";
  const Response bad = handle(request);
  EXPECT_EQ(bad.status, 422);
  EXPECT_NE(bad.body.find("accelerometer:3"), std::string::npos) << bad.body;

  // A stream without gravity in it (median |a| far below 1 m/s², as in a linear-acceleration
  // export): refused, with the cause, and nothing stored.
  std::vector<core::Sample> linear = walk.accelerometer;
  for (core::Sample& sample : linear) sample.value -= Eigen::Vector3d(0.0, 0.0, 9.80665);
  for (core::Sample& sample : linear) sample.value *= 0.02;
  std::ostringstream linear_csv;
  formats::write_csv_stream(linear_csv, linear);
  request.files.clear();
  add_uploaded_file(request, "accelerometer", linear_csv.str());
  const std::string fresh = create();
  request.path = "/v1/sessions/" + fresh + "/recording";
  const Response refused = handle(request);
  EXPECT_EQ(refused.status, 422);
  EXPECT_NE(refused.body.find("linear acceleration"), std::string::npos) << refused.body;
  EXPECT_EQ(call_json("GET", "/v1/sessions/" + fresh)["samples"], 0);
}

TEST_F(ServiceTest, RecordingInAnotherFormatIsDetectedOrNamedAndImported) {
  // The corridor's accelerometer as phyphox exports "Acceleration with g".
  const core::SimulatedWalk walk = core::simulate_walk(core::corridor_scenario());
  const std::string phyphox = phyphox_acceleration_csv(walk.accelerometer);
  const auto upload = [&](const std::string& query, const std::string& content) {
    Request request;
    request.method = "POST";
    request.path = "/v1/sessions/" + create({{"settings", {{"gyroscope", false}}}}) + "/recording";
    if (!query.empty()) request.query.emplace("format", query);
    request.content_type = "multipart/form-data";
    add_uploaded_file(request, "recording", content);
    return handle(request);
  };
  for (const std::string format : {"", "auto", "phyphox"}) {
    const Response response = upload(format, phyphox);
    ASSERT_EQ(response.status, 200) << format << ": " << response.body;
    const nlohmann::json session = nlohmann::json::parse(response.body);
    EXPECT_EQ(session["status"], "ended");
    EXPECT_EQ(session["samples"].get<std::size_t>(), walk.accelerometer.size());
    EXPECT_NEAR(session["summary"]["steps"].get<double>(), 88.0, 1.0) << format;
  }
  EXPECT_EQ(upload("bogus", phyphox).status, 400);
  const Response wrong = upload("ipin", phyphox);  // named, but not what the file is
  EXPECT_EQ(wrong.status, 422) << wrong.body;
  const Response unknown = upload("", "hello\nworld\n");
  EXPECT_EQ(unknown.status, 422);
  EXPECT_NE(unknown.body.find("recording: cannot detect the format"), std::string::npos)
      << unknown.body;
  EXPECT_EQ(unknown.body.find("pedonav-upload"), std::string::npos);  // no temporary path
  // No temporary file is made (the parts are read as bytes).
  for (const auto& entry :
       std::filesystem::directory_iterator(std::filesystem::temp_directory_path())) {
    EXPECT_FALSE(entry.path().filename().string().starts_with("pedonav-upload-" +
                                                              std::to_string(getpid()) + "-"))
        << entry.path();
  }
}

TEST_F(ServiceTest, SignalShowsTheMagnitudeTheDetectorComparesAndTheStepsInTheWindow) {
  const core::SimulatedWalk walk = core::simulate_walk(core::corridor_scenario());
  const std::int64_t from = 10'000'000'000;
  const std::int64_t to = 15'000'000'000;
  for (const core::Mode mode : {core::Mode::kDefault, core::Mode::kPaper}) {
    const std::string mode_name(core::mode_name(mode));
    SCOPED_TRACE(mode_name);
    const std::string id =
        create({{"settings", {{"mode", mode_name}, {"calibration", {{"preset", "saleh2012"}}}}}});
    for (const nlohmann::json& batch : one_second_batches(walk)) {
      call_json("POST", "/v1/sessions/" + id + "/batches", batch);
    }
    const nlohmann::json signal =
        call_json("GET", "/v1/sessions/" + id + "/signal?from_t_ns=" + std::to_string(from) +
                             "&to_t_ns=" + std::to_string(to));
    EXPECT_EQ(signal["detection"]["kind"], mode == core::Mode::kPaper ? "threshold" : "adaptive");

    // Independently: the walk's accelerometer, calibrated and smoothed as the mode does.
    core::PipelineSettings settings = core::settings_for(mode);
    settings.calibration = core::saleh2012_calibration();
    core::Smoother smoother(settings.accel_smoothing);
    std::vector<std::array<double, 3>> expected;
    for (const core::Sample& sample : walk.accelerometer) {
      if (sample.t_ns > to) break;
      const Eigen::Vector3d accel = core::apply(settings.calibration.accelerometer, sample.value);
      const double smoothed = smoother.update(sample.t_ns, accel).norm();
      if (sample.t_ns >= from) {
        expected.push_back({static_cast<double>(sample.t_ns), accel.norm(), smoothed});
      }
    }
    const nlohmann::json& points = signal["points"];
    ASSERT_EQ(points.size(), expected.size());
    ASSERT_GT(points.size(), 200u);  // 5 s at 50 Hz
    for (std::size_t i = 0; i < points.size(); ++i) {
      ASSERT_EQ(points[i].size(), 5u);
      EXPECT_EQ(points[i][0].get<std::int64_t>(), static_cast<std::int64_t>(expected[i][0]));
      EXPECT_NEAR(points[i][1].get<double>(), expected[i][1], 1e-12);
      EXPECT_NEAR(points[i][2].get<double>(), expected[i][2], 1e-12);
      if (mode == core::Mode::kPaper) {  // the paper's fixed T both ways
        EXPECT_EQ(points[i][3].get<double>(), 10.8);
        EXPECT_EQ(points[i][4].get<double>(), 10.8);
      } else {
        EXPECT_GT(points[i][3].get<double>(), points[i][4].get<double>());
      }
    }
    if (mode == core::Mode::kDefault) {
      // The band sits around the running mean of the magnitude (k = h), as wide as its spread:
      // compared with the plain mean and deviation of the last 2 s.
      double sum = 0.0;
      double sum_squares = 0.0;
      std::size_t n = 0;
      for (std::size_t i = expected.size(); i-- > 0 && expected[i][0] > to - 2e9; ++n) {
        sum += expected[i][2];
        sum_squares += expected[i][2] * expected[i][2];
      }
      const double mean = sum / static_cast<double>(n);
      const double sigma = std::sqrt(sum_squares / static_cast<double>(n) - mean * mean);
      const nlohmann::json& last = points.back();
      const double arm = last[3].get<double>();
      const double release = last[4].get<double>();
      EXPECT_NEAR((arm + release) / 2.0, mean, 0.3);
      EXPECT_GT((arm - release) / 0.8, 0.5 * sigma);
      EXPECT_LT((arm - release) / 0.8, 2.0 * sigma);
    }

    // The steps listed are the session's steps in the window, each where the magnitude fell
    // below the level for a step (T, or the band's lower edge).
    std::vector<std::int64_t> in_window;
    const nlohmann::json all_steps = call_json("GET", "/v1/sessions/" + id + "/steps?limit=10000");
    for (const nlohmann::json& step : all_steps["steps"]) {
      const auto t_ns = step["t_ns"].get<std::int64_t>();
      if (t_ns >= from && t_ns <= to) in_window.push_back(t_ns);
    }
    ASSERT_EQ(signal["steps"].size(), in_window.size());
    EXPECT_GE(in_window.size(), 7u);  // 88 steps in 51.7 s: ~8.5 in 5 s
    for (std::size_t i = 0; i < in_window.size(); ++i) {
      EXPECT_EQ(signal["steps"][i]["t_ns"].get<std::int64_t>(), in_window[i]);
      const auto at = std::find_if(points.begin(), points.end(), [&](const nlohmann::json& point) {
        return point[0].get<std::int64_t>() == in_window[i];
      });
      ASSERT_NE(at, points.end());
      ASSERT_NE(at, points.begin());
      const nlohmann::json& before = *std::prev(at);
      EXPECT_LT((*at)[2].get<double>(), (*at)[4].get<double>());
      EXPECT_GE(before[2].get<double>(), before[4].get<double>());
    }

    // The track starts at the first accelerometer sample, also when that is t_ns = 0.
    const nlohmann::json track = call_json("GET", "/v1/sessions/" + id + "/track?limit=1");
    ASSERT_EQ(track["points"].size(), 1u);
    EXPECT_EQ(track["points"][0]["t_ns"].get<std::int64_t>(), walk.accelerometer.front().t_ns);

    // Default window: 10 s from the first accelerometer sample.
    const nlohmann::json first = call_json("GET", "/v1/sessions/" + id + "/signal");
    EXPECT_EQ(first["from_t_ns"].get<std::int64_t>(), walk.accelerometer.front().t_ns);
    EXPECT_EQ(first["to_t_ns"].get<std::int64_t>(),
              walk.accelerometer.front().t_ns + 10'000'000'000);
    EXPECT_EQ(call("GET", "/v1/sessions/" + id + "/signal?from_t_ns=0&to_t_ns=200000000000").status,
              400);
    EXPECT_EQ(call("GET", "/v1/sessions/" + id + "/signal?from_t_ns=5&to_t_ns=4").status, 400);
  }
  EXPECT_EQ(call("GET", "/v1/sessions/nope/signal").status, 404);
}

// The signal is the pipeline's own. Seconds 10-19 of the walk arrive gyroscope first: the merger
// releases the gyroscope samples after max_hold_s (5 s) without accelerometer, so the
// accelerometer samples sent next for seconds 10 to ~14 are late and dropped. They are stored with
// their batches but shaped neither the steps nor the curve, and the signal does not show them.
// Ten seconds of gyroscope ahead of the accelerometer: the accelerometer batches whose samples the
// merger would drop get 422 and are not stored, so the signal, replayed from the stored batches,
// shows exactly the accelerometer samples that were accepted.
TEST_F(ServiceTest, SignalReplaysThePipelineOfTheStoredBatches) {
  const core::SimulatedWalk walk = core::simulate_walk(core::corridor_scenario());
  const std::string id = create();
  const std::vector<nlohmann::json> batches = one_second_batches(walk);
  std::int64_t seq = 0;
  std::size_t refused = 0;
  std::set<std::int64_t> refused_t_ns;
  const auto post = [&](nlohmann::json batch) {
    batch["seq"] = seq++;
    const Response response = call("POST", "/v1/sessions/" + id + "/batches", batch.dump());
    if (response.status == 422) {
      ++refused;
      for (const nlohmann::json& sample : batch["accelerometer"]) {
        refused_t_ns.insert(sample[0].get<std::int64_t>());
      }
    } else {
      EXPECT_EQ(response.status, 200) << response.body;
    }
  };
  for (std::size_t i = 0; i < 10; ++i) post(batches[i]);
  for (std::size_t i = 10; i < 20; ++i) post({{"gyroscope", batches[i]["gyroscope"]}});
  for (std::size_t i = 10; i < 20; ++i) post({{"accelerometer", batches[i]["accelerometer"]}});
  for (std::size_t i = 20; i < batches.size(); ++i) post(batches[i]);
  call_json("POST", "/v1/sessions/" + id + "/end", nlohmann::json::object());
  EXPECT_GE(refused, 4u);  // ~4 s more than the merger's hold behind
  EXPECT_EQ(call_json("GET", "/v1/sessions/" + id)["summary"]["late_samples"], 0);

  const std::int64_t from = 8'000'000'000;
  const std::int64_t to = 22'000'000'000;
  const nlohmann::json signal =
      call_json("GET", "/v1/sessions/" + id + "/signal?from_t_ns=" + std::to_string(from) +
                           "&to_t_ns=" + std::to_string(to));
  const auto accepted_in_window = std::count_if(
      walk.accelerometer.begin(), walk.accelerometer.end(), [&](const core::Sample& s) {
        return s.t_ns >= from && s.t_ns <= to && refused_t_ns.count(s.t_ns) == 0;
      });
  EXPECT_EQ(static_cast<std::int64_t>(signal["points"].size()), accepted_in_window);

  const nlohmann::json stored = call_json("GET", "/v1/sessions/" + id + "/steps?limit=10000");
  std::vector<nlohmann::json> stored_in_window;
  for (const nlohmann::json& step : stored["steps"]) {
    const auto t_ns = step["t_ns"].get<std::int64_t>();
    if (t_ns >= from && t_ns <= to) stored_in_window.push_back(step);
  }
  ASSERT_EQ(signal["steps"].size(), stored_in_window.size());
  EXPECT_GE(stored_in_window.size(), 10u);
  for (std::size_t i = 0; i < stored_in_window.size(); ++i) {
    EXPECT_EQ(signal["steps"][i]["t_ns"], stored_in_window[i]["t_ns"]);
    EXPECT_EQ(signal["steps"][i]["index"], stored_in_window[i]["index"]);
  }
}

// What a client and an operator read: a malformed body's problem without the JSON library's
// internal tag, and routes in metrics and logs named by their template, not their regex.
TEST_F(ServiceTest, MalformedJsonAndRouteNamesReadAsTheApiDoes) {
  for (const auto& [path, body] :
       {std::pair{std::string("/v1/sessions"), std::string("{\"name\": ]")},
        std::pair{"/v1/sessions/" + create() + "/batches", std::string("{\"seq\": 0, ]")}}) {
    const Response response = call("POST", path, body);
    EXPECT_EQ(response.status, 400) << path;
    const std::string detail = nlohmann::json::parse(response.body)["detail"];
    EXPECT_TRUE(detail.starts_with("malformed JSON: parse error at line 1")) << detail;
    EXPECT_EQ(detail.find("json.exception"), std::string::npos) << detail;
  }
  Request request;
  request.method = "GET";
  request.path = "/v1/sessions/abc/steps";
  std::string name;
  handle(request, &name);
  EXPECT_EQ(name, "/v1/sessions/{id}/steps");
  request.path = "/v1/devices/pixel-7/calibration";
  request.method = "PUT";
  handle(request, &name);
  EXPECT_EQ(name, "/v1/devices/{id}/calibration");
}

TEST_F(ServiceTest, OpenApiDocumentDescribesEveryRoute) {
  const nlohmann::json doc = call_json("GET", "/v1/openapi.json");
  EXPECT_EQ(doc["openapi"], "3.1.0");
  for (const Router::Route& route : router_->routes()) {
    // "/v1/sessions/([A-Za-z0-9_-]{1,64})/steps" → "/v1/sessions/{session_id}/steps"
    std::string path = std::regex_replace(route.pattern, std::regex("/v1/sessions/\\([^)]*\\)"),
                                          "/v1/sessions/{session_id}");
    path =
        std::regex_replace(path, std::regex("/v1/devices/\\([^)]*\\)"), "/v1/devices/{device_id}");
    path = std::regex_replace(path, std::regex("/v1/push-tokens/\\([^)]*\\)"),
                              "/v1/push-tokens/{token_id}");
    path = std::regex_replace(path, std::regex("/v1/push/sensorlogger/\\([^)]*\\)"),
                              "/v1/push/sensorlogger/{token}");
    std::string method = route.method;
    std::transform(method.begin(), method.end(), method.begin(), ::tolower);
    ASSERT_TRUE(doc["paths"].contains(path)) << path;
    EXPECT_TRUE(doc["paths"][path].contains(method)) << method << " " << path;
  }
}

TEST_F(ServiceTest, MetricsCountWhatWasAccepted) {
  const std::string id = create();
  metrics_.record_batch(0);
  call_json("POST", "/v1/sessions/" + id + "/batches",
            {{"seq", 0}, {"accelerometer", {{1000, 0.0, 0.0, 9.8}}}});
  const Response response = call("GET", "/metrics");
  EXPECT_EQ(response.content_type, "text/plain; version=0.0.4");
  EXPECT_NE(response.body.find("pedonav_samples_total 1\n"), std::string::npos) << response.body;
  EXPECT_NE(response.body.find("pedonav_sessions_created_total 1\n"), std::string::npos);
  EXPECT_NE(response.body.find("pedonav_sessions_resident 1\n"), std::string::npos);
}

}  // namespace
}  // namespace pedonav::api

namespace pedonav::api {

TEST_F(ServiceTest, SequenceNumbersAcrossTheWholeRangeAreCountedWithoutWalkingTheGap) {
  const std::string id = create();
  const std::string batches = "/v1/sessions/" + id + "/batches";
  call_json("POST", batches, {{"seq", 3}, {"accelerometer", {{1000, 0, 0, 9.8}}}});
  // The largest seq a batch may carry: the gap below it is counted, not enumerated.
  const nlohmann::json ack = call_json(
      "POST", batches, {{"seq", formats::kMaxBatchSeq}, {"accelerometer", {{2000, 0, 0, 9.8}}}});
  EXPECT_EQ(ack["missing_count"].get<std::int64_t>(), formats::kMaxBatchSeq - 1);
  EXPECT_EQ(ack["missing_seqs"].size(), 100u);
  EXPECT_EQ(ack["missing_seqs"][0], 0);
  EXPECT_EQ(ack["missing_seqs"][3], 4);
  const nlohmann::json session = call_json("GET", "/v1/sessions/" + id);
  EXPECT_EQ(session["max_seq"].get<std::int64_t>(), formats::kMaxBatchSeq);
  EXPECT_EQ(session["missing_count"].get<std::int64_t>(), formats::kMaxBatchSeq - 1);
  EXPECT_EQ(call("DELETE", "/v1/sessions/" + id).status, 204);

  const Response beyond = call("POST", "/v1/sessions/" + create() + "/batches",
                               R"({"seq": 9007199254740992, "accelerometer": []})");
  EXPECT_EQ(beyond.status, 422);
  EXPECT_EQ(nlohmann::json::parse(beyond.body)["pointer"], "/seq");
}

TEST_F(ServiceTest, SampleTimesBeyondThirtyTwoBitsStaySixtyFourBit) {
  const std::string id = create();
  const std::int64_t t_ns = 3'040'000'000;  // read back as int this was -1254967296
  call_json("POST", "/v1/sessions/" + id + "/batches",
            {{"seq", 0},
             {"accelerometer", {{t_ns - 20'000'000, 0, 0, 9.8}, {t_ns, 0, 0, 9.8}}},
             {"gyroscope", {{t_ns - 20'000'000, 0, 0, 0}, {t_ns, 0, 0, 0}}}});
  call_json("POST", "/v1/sessions/" + id + "/end");
  EXPECT_EQ(call_json("GET", "/v1/sessions/" + id)["last_sample_t_ns"].get<std::int64_t>(), t_ns);
  EXPECT_EQ(call_json("GET", "/v1/sessions")["sessions"][0]["last_sample_t_ns"].get<std::int64_t>(),
            t_ns);
}

TEST_F(ServiceTest, JsonEndpointsRefuseOtherMediaTypes) {
  Request form;
  form.method = "POST";
  form.path = "/v1/sessions";
  form.content_type = "text/plain";  // what a cross-site form can send without a preflight
  form.body = "{}";
  const Response refused = handle(form);
  EXPECT_EQ(refused.status, 415) << refused.body;
  EXPECT_EQ(refused.content_type, "application/problem+json");
  EXPECT_EQ(call_json("GET", "/v1/sessions")["sessions"].size(), 0u);
  form.body.clear();
  EXPECT_EQ(handle(form).status, 415);
  form.content_type.clear();  // `curl -X POST URL`: no body, no type
  EXPECT_EQ(handle(form).status, 201);
}

TEST_F(ServiceTest, TextThatIsNotUtf8IsRefusedAndNeverBreaksTheProblem) {
  const Response path = call("GET", "/v1/sessions/\xff");
  EXPECT_EQ(path.status, 400);
  EXPECT_TRUE(nlohmann::json::accept(path.body));
  const Response body = call("POST", "/v1/sessions", "{\"name\": \"\xff\"}");
  EXPECT_EQ(body.status, 400) << body.body;
  EXPECT_TRUE(nlohmann::json::accept(body.body));
  EXPECT_EQ(call("GET", "/v1/sessions?cursor=garbage").status, 400);
}

// A merge patch nested 50,000 deep overflowed a worker's stack (issue 29): every JSON body is held
// to 64 levels while it is parsed, and the problem names the first level beyond.
TEST_F(ServiceTest, JsonNestedDeeperThan64LevelsIs422WithThePointer) {
  const std::string id = create({});
  const nlohmann::json settings_before = call_json("GET", "/v1/sessions/" + id)["settings"];
  const auto settings_nested = [](std::size_t levels) {  // the body's own level is the first
    std::string body = R"({"settings":)";
    for (std::size_t i = 1; i < levels; ++i) body += R"({"a":)";
    body += "1";
    for (std::size_t i = 1; i < levels; ++i) body += "}";
    return body + "}";
  };
  std::string level_65 = "/settings";
  for (int i = 0; i < 63; ++i) level_65 += "/a";
  for (const auto& [method, target] :
       std::vector<std::pair<std::string, std::string>>{{"PATCH", "/v1/sessions/" + id},
                                                        {"PUT", "/v1/sessions/deep"},
                                                        {"POST", "/v1/sessions"}}) {
    SCOPED_TRACE(method + " " + target);
    const Response deep = call(method, target, settings_nested(50'000));
    ASSERT_EQ(deep.status, 422) << deep.body;
    const nlohmann::json problem = nlohmann::json::parse(deep.body);
    EXPECT_EQ(problem["pointer"], level_65);
    EXPECT_EQ(problem["detail"], "nested deeper than 64 levels");
    // 64 levels are parsed, and refused for what they say (a setting named "a").
    const Response at_limit = call(method, target, settings_nested(64));
    EXPECT_EQ(at_limit.status, 422) << at_limit.body;
    EXPECT_EQ(nlohmann::json::parse(at_limit.body)["pointer"], "/settings/a");
  }
  const Response arrays =
      call("PUT", "/v1/devices/phone/calibration",
           R"({"accelerometer":{"scale":)" + std::string(100, '[') + std::string(100, ']') + "}}");
  EXPECT_EQ(arrays.status, 422) << arrays.body;
  std::string array_level_65 = "/accelerometer/scale";
  for (int i = 0; i < 62; ++i) array_level_65 += "/0";
  EXPECT_EQ(nlohmann::json::parse(arrays.body)["pointer"], array_level_65);
  EXPECT_EQ(call_json("GET", "/v1/sessions/" + id)["settings"], settings_before);
}

}  // namespace pedonav::api
