// The store failing under the service (SQLite triggers that abort one statement, planted through a
// second connection while the service runs): during ingest, gap filling and end. Each time the
// request is not acknowledged (503, retry), nothing half-written is served, and once the store
// works again the session continues to the result of a session that never saw a failure.

#include "tests/api/service_fixture.h"
#include "tests/sqlite_exec.h"

namespace pedonav::api {
namespace {

using nlohmann::json;

class StoreFailureTest : public ServiceTest {
 protected:
  void SetUp() override {
    ServiceTest::SetUp();
    walk_ = core::simulate_walk(core::corridor_scenario());
    batches_ = one_second_batches(walk_);
    // The session a failure-free run gives.
    const std::string reference = create();
    for (const json& batch : batches_) call_json("POST", path(reference) + "/batches", batch);
    expected_ = call_json("POST", path(reference) + "/end")["summary"];
  }

  static std::string path(const std::string& id) { return "/v1/sessions/" + id; }

  void sql(const std::string& statement) { testing::exec_sql(dir_ / "test.db", statement); }
  void refuse(const std::string& when) {
    sql("CREATE TRIGGER refuse " + when + " BEGIN SELECT RAISE(ABORT, 'injected failure'); END");
  }
  void repair() { sql("DROP TRIGGER refuse"); }

  // What a client reads of the session: its summary, and the steps the store serves.
  std::pair<json, std::size_t> served(const std::string& id) {
    const json session = call_json("GET", path(id));
    return {session, call_json("GET", path(id) + "/steps?limit=10000")["steps"].size()};
  }

  void expect_final_result(const std::string& id) {
    const json summary = call_json("POST", path(id) + "/end")["summary"];
    EXPECT_EQ(summary["steps"], expected_["steps"]);
    EXPECT_EQ(summary["distance_m"], expected_["distance_m"]);  // bit for bit
    EXPECT_EQ(summary["heading"], expected_["heading"]);
    EXPECT_EQ(served(id).second, expected_["steps"].get<std::size_t>());
  }

  core::SimulatedWalk walk_;
  std::vector<json> batches_;
  json expected_;
};

TEST_F(StoreFailureTest, AFailedBatchIsNotAcknowledgedAndItsRetryContinuesTheSession) {
  const std::string id = create();
  json ack;
  for (std::size_t i = 0; i < 20; ++i) ack = call_json("POST", path(id) + "/batches", batches_[i]);
  refuse("BEFORE INSERT ON track_chunks WHEN NEW.first_t_ns > " +
         std::to_string(batches_[20]["accelerometer"][0][0].get<std::int64_t>()));
  const Response failed = call("POST", path(id) + "/batches", batches_[20].dump());
  EXPECT_EQ(failed.status, 503) << failed.body;
  EXPECT_NE(failed.body.find("retry"), std::string::npos) << failed.body;

  // Nothing of batch 20 is served: not its row, not its steps, not its summary.
  const auto [session, steps] = served(id);
  EXPECT_EQ(session["batches"], 20);
  EXPECT_EQ(session["max_seq"], 19);
  EXPECT_EQ(session["summary"]["steps"], ack["steps"]);
  EXPECT_EQ(steps, ack["steps"].get<std::size_t>());

  repair();
  for (std::size_t i = 20; i < batches_.size(); ++i) {
    EXPECT_FALSE(call_json("POST", path(id) + "/batches", batches_[i])["duplicate"].get<bool>());
  }
  expect_final_result(id);
}

TEST_F(StoreFailureTest, AFailedGapFillServesTheOldResultsUntilItsRetryRecomputes) {
  const std::string id = create();
  for (std::size_t i = 0; i < batches_.size(); ++i) {
    if (i != 10) call_json("POST", path(id) + "/batches", batches_[i]);
  }
  // The gap's batch is stored, then the session's results are replaced: that replacement fails.
  refuse("BEFORE DELETE ON steps");
  const Response failed = call("POST", path(id) + "/batches", batches_[10].dump());
  EXPECT_EQ(failed.status, 503) << failed.body;
  repair();

  // The batch was committed before the failure, its recomputation was not: the results served are
  // still those from before it, steps and summary agreeing, and the seq is still listed missing,
  // so the client sends it again. That retry is a duplicate, and it recomputes the session.
  const auto [before, steps_before] = served(id);
  EXPECT_EQ(before["missing_seqs"], json::array({10})) << before.dump();
  EXPECT_EQ(steps_before, before["summary"]["steps"].get<std::size_t>());
  EXPECT_TRUE(call_json("POST", path(id) + "/batches", batches_[10])["duplicate"].get<bool>());
  const auto [after, steps_after] = served(id);
  EXPECT_TRUE(after["missing_seqs"].empty()) << after.dump();
  EXPECT_EQ(steps_after, after["summary"]["steps"].get<std::size_t>());
  expect_final_result(id);
}

TEST_F(StoreFailureTest, AFailedEndLeavesTheSessionActiveUntilEndIsRetried) {
  const std::string id = create();
  for (const json& batch : batches_) call_json("POST", path(id) + "/batches", batch);
  refuse("BEFORE UPDATE OF summary_json ON sessions WHEN NEW.summary_json LIKE '%\"ended\"%'");
  const Response failed = call("POST", path(id) + "/end");
  EXPECT_EQ(failed.status, 503) << failed.body;
  EXPECT_EQ(served(id).first["status"], "active");
  repair();
  expect_final_result(id);
  EXPECT_EQ(served(id).first["status"], "ended");
}

}  // namespace
}  // namespace pedonav::api
