// The statuses the OpenAPI document lists and no other route test produces, each produced here
// (and so validated against the document by ctest openapi_responses, which reads the log the
// fixture writes): every operation taking a key refuses a request without one (401), every JSON
// body of another media type is refused (415), every malformed JSON body is 400; then the limits
// and the store failures of the operations that have them. The operations come from the document
// the server serves, so one added later is tried too.
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <cctype>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "tests/api/service_fixture.h"
#include "tests/storage/failing_vfs.h"

namespace pedonav::api {
namespace {

using nlohmann::json;

const std::string kKey = "alice-key-0123456789";

struct Operation {
  std::string method;  // upper case
  std::string path;    // the template's parameters filled in: session s1, device d1, ...
  json spec;           // the operation object of the document
};

class DocumentedStatusesTest : public ServiceTest {
 protected:
  // Every operation of the document listing `status`.
  std::vector<Operation> operations_listing(int status) {
    const json document = call_json("GET", "/v1/openapi.json");
    std::vector<Operation> found;
    for (const auto& [path_template, methods] : document["paths"].items()) {
      for (const auto& [method, operation] : methods.items()) {
        if (!operation.is_object() || !operation.contains("responses") ||
            !operation["responses"].contains(std::to_string(status))) {
          continue;
        }
        std::string path = path_template;
        for (const auto& [name, value] : {std::pair<std::string, std::string>{"{session_id}", "s1"},
                                          {"{device_id}", "d1"},
                                          {"{token_id}", "pt_0123456789abcdef"},
                                          {"{token}", "t1"}}) {
          if (const std::size_t at = path.find(name); at != std::string::npos) {
            path.replace(at, name.size(), value);
          }
        }
        std::string upper = method;
        for (char& c : upper) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
        found.push_back({upper, path, operation});
      }
    }
    EXPECT_FALSE(found.empty()) << "no operation lists " << status;
    return found;
  }

  static bool takes_json(const json& operation) {
    return operation.contains("requestBody") &&
           operation["requestBody"]["content"].contains("application/json");
  }

  static std::string path(const std::string& id) { return "/v1/sessions/" + id; }

  // Runs `statement` on the store's file through a second connection, under the service.
  void sql(const std::string& statement) {
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open((dir_ / "test.db").c_str(), &db), SQLITE_OK);
    EXPECT_EQ(sqlite3_exec(db, statement.c_str(), nullptr, nullptr, nullptr), SQLITE_OK)
        << sqlite3_errmsg(db);
    sqlite3_close(db);
  }
};

TEST_F(DocumentedStatusesTest, EveryOperationTakingAKeyRefusesARequestWithoutOne) {
  open("alice:" + kKey);
  for (const Operation& operation : operations_listing(401)) {
    const Response response = call(operation.method, operation.path, "{}");
    EXPECT_EQ(response.status, 401) << operation.method << " " << operation.path;
    EXPECT_EQ(response.content_type, "application/problem+json") << operation.path;
  }
}

TEST_F(DocumentedStatusesTest, EveryJsonBodyOfAnotherMediaTypeIs415) {
  call_json("PUT", path("s1"), json::object(), 201);
  for (const Operation& operation : operations_listing(415)) {
    // The push answers the app 499 for any body it cannot use (validate_responses.mjs lists the
    // document's 415 there as not produced).
    if (operation.path.starts_with("/v1/push/")) continue;
    const Response response = call(operation.method, operation.path, "{}", "", "text/plain");
    EXPECT_EQ(response.status, 415) << operation.method << " " << operation.path;
  }
}

TEST_F(DocumentedStatusesTest, EveryMalformedJsonBodyIs400) {
  call_json("PUT", path("s1"), json::object(), 201);
  std::size_t tried = 0;
  for (const Operation& operation : operations_listing(400)) {
    if (!takes_json(operation.spec)) continue;  // its 400 is a query's or an upload's
    ++tried;
    const Response response = call(operation.method, operation.path, "{]");
    EXPECT_EQ(response.status, 400)
        << operation.method << " " << operation.path << ": " << response.body;
  }
  EXPECT_GT(tried, 4u);
}

TEST_F(DocumentedStatusesTest, LimitsAre413) {
  limits_.max_sessions_per_owner = 1;
  limits_.max_samples_per_batch = 2;
  reopen("");
  call_json("PUT", path("s1"), json::object(), 201);
  const Response second = call("PUT", path("s2"), "{}");
  EXPECT_EQ(second.status, 413) << second.body;
  const Response estimate = call("POST", "/v1/devices/d1/calibration/estimate",
                                 R"({"accelerometer": [[0, 0, 0, 9.8], [1, 0, 0, 9.8],
                                                       [2, 0, 0, 9.8]]})");
  EXPECT_EQ(estimate.status, 413) << estimate.body;
}

TEST_F(DocumentedStatusesTest, AStoreFailingIs503) {
  call_json("PUT", path("s1"), json::object(), 201);
  // A write refused (a trigger aborting it), then a read (the table gone from under the service).
  sql("CREATE TRIGGER refuse BEFORE UPDATE ON sessions BEGIN SELECT RAISE(ABORT, 'injected'); END");
  const Response changed = call("PATCH", path("s1"), R"({"settings": {"step_length_m": 0.8}})");
  EXPECT_EQ(changed.status, 503) << changed.body;
  sql("ALTER TABLE sessions RENAME TO sessions_away");
  const Response ticket = call("POST", path("s1") + "/events/ticket");
  EXPECT_EQ(ticket.status, 503) << ticket.body;
}

TEST_F(DocumentedStatusesTest, AnUploadTheStoreFailsIs503AndStoresNothing) {
  call_json("PUT", path("s1"), json::object(), 201);
  sql("CREATE TRIGGER refuse BEFORE INSERT ON batches BEGIN SELECT RAISE(ABORT, 'injected'); END");
  const Response upload =
      call("POST", path("s1") + "/recording?format=csv",
           "t,x,y,z\n0.00,0,0,9.8\n0.01,0,0,9.8\n0.02,0,0,9.8\n", "", "text/csv");
  EXPECT_EQ(upload.status, 503) << upload.body;
  EXPECT_EQ(call_json("GET", path("s1"))["batches"], 0);
}

// /readyz answers ready, and unready once a checkpoint could not write the database file back
// (tests/storage/failing_vfs.h drops its writes and fails its sync).
TEST_F(DocumentedStatusesTest, ReadyzIsReadyThenUnreadyOnceTheDatabaseFileFails) {
  storage::testing::FailingVfs::install();
  reopen("");  // the store's connections through the shim
  EXPECT_EQ(call("GET", "/readyz").status, 200);
  call_json("PUT", path("s1"), json::object(), 201);
  storage::testing::FailingVfs::arm(true);
  Response ready = call("GET", "/readyz");
  // ~5 pages a batch: the checkpointer's first pass, after ~1,000 frames, fails.
  for (std::int64_t seq = 0; ready.status == 200 && seq < 3000; ++seq) {
    storage::BatchWrite write;
    write.session_id = "s1";
    write.batch = {seq, 1, 0, std::string(16'500, 'x')};
    write.summary_json = "{}";
    try {
      store_->append_batch(write);
    } catch (const storage::StoreError&) {
    }
    ready = call("GET", "/readyz");
  }
  storage::testing::FailingVfs::arm(false);
  EXPECT_EQ(ready.status, 503) << ready.body;
  EXPECT_EQ(json::parse(ready.body)["status"], "storage unavailable");
}

}  // namespace
}  // namespace pedonav::api
