// The router's matching: literal routes, one-segment captures, 404 and 405.
#include "api/router.h"

#include <gtest/gtest.h>

#include <stdexcept>
#include <string>

namespace pedonav::api {
namespace {

Request request_for(const std::string& method, const std::string& path) {
  Request request;
  request.method = method;
  request.path = path;
  return request;
}

// A handler that answers with its route's label and the captures it was given.
Handler labelled(const std::string& label) {
  return [label](const Request& request) {
    std::string text = label;
    for (const std::string& param : request.path_params) text += " " + param;
    return Response::json(200, text);
  };
}

class RouterTest : public ::testing::Test {
 protected:
  void SetUp() override {
    router_.add("GET", "/v1/openapi.json", labelled("openapi"), true);
    router_.add("GET", "/v1/sessions/([A-Za-z0-9_-]{1,8})", labelled("get"), true);
    router_.add("DELETE", "/v1/sessions/([A-Za-z0-9_-]{1,8})", labelled("delete"), true);
    router_.add("POST", "/v1/sessions/([A-Za-z0-9_-]{1,8})/batches", labelled("batch"), true);
    router_.add("GET", "/v1/devices/([A-Za-z0-9_.:-]{1,16})/calibration", labelled("device"), true);
  }

  Response handle(const std::string& method, const std::string& path,
                  std::string* route_name = nullptr) const {
    return router_.handle(request_for(method, path), route_name);
  }

  Router router_;
};

TEST_F(RouterTest, ACaptureIsGivenToTheHandlerAndNamedAsATemplate) {
  std::string name;
  const Response response = handle("POST", "/v1/sessions/walk_1/batches", &name);
  EXPECT_EQ(response.status, 200);
  EXPECT_EQ(response.body, "batch walk_1");
  EXPECT_EQ(name, "/v1/sessions/{id}/batches");
  EXPECT_EQ(handle("GET", "/v1/sessions/walk_1").body, "get walk_1");
  EXPECT_EQ(handle("GET", "/v1/devices/pixel.7:a/calibration").body, "device pixel.7:a");
}

TEST_F(RouterTest, ALiteralRouteMatchesOnlyItsOwnText) {
  EXPECT_EQ(handle("GET", "/v1/openapi.json").body, "openapi");
  // A '.' in a route is a dot, not any character.
  EXPECT_EQ(handle("GET", "/v1/openapiXjson").status, 404);
  EXPECT_EQ(handle("GET", "/v1/openapi.json/").status, 404);
}

TEST_F(RouterTest, ASegmentTheCaptureRefusesIsNotFound) {
  EXPECT_EQ(handle("GET", "/v1/sessions/").status, 404);
  EXPECT_EQ(handle("GET", "/v1/sessions/has.dot").status, 404);
  EXPECT_EQ(handle("GET", "/v1/sessions/toolongid9").status, 404);
  EXPECT_EQ(handle("GET", "/v1/sessions/a/b").status, 404);
  EXPECT_EQ(handle("POST", "/v1/sessions//batches").status, 404);
  EXPECT_EQ(handle("POST", "/v1/sessions/a/b/batches").status, 404);
}

TEST_F(RouterTest, AnotherMethodOnAKnownPathIsNotAllowed) {
  std::string name = "stale";
  const Response response = handle("PUT", "/v1/sessions/walk_1", &name);
  EXPECT_EQ(response.status, 405);
  EXPECT_EQ(name, "");
  bool has_allow = false;
  for (const auto& [header, value] : response.headers) {
    if (header == "Allow") {
      has_allow = true;
      EXPECT_EQ(value, "GET, DELETE");
    }
  }
  EXPECT_TRUE(has_allow);
  EXPECT_EQ(handle("GET", "/v1/sessions/walk_1/batches").status, 405);
  EXPECT_EQ(handle("PUT", "/v1/devices/pixel.7:a/calibration").status, 405);
}

TEST(RouterPatternTest, MoreThanOneCaptureIsRefusedWhenTheRouteIsAdded) {
  Router router;
  EXPECT_THROW(router.add("GET", "/v1/devices/([a-z]+)/x/([a-z]+)", labelled("two")),
               std::invalid_argument);
  EXPECT_THROW(router.add("GET", "/v1/devices/(([a-z]+))", labelled("nested")),
               std::invalid_argument);
  EXPECT_THROW(router.add("GET", "/v1/devices/([a-z]+", labelled("open")), std::invalid_argument);
}

}  // namespace
}  // namespace pedonav::api
