#pragma once

#include <fcntl.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "api/metrics.h"
#include "api/read_tickets.h"
#include "api/router.h"
#include "api/routes.h"
#include "core/simulator.h"
#include "service/session_service.h"
#include "storage/store.h"

namespace pedonav::api {

// A JSON batch of the samples in [begin_ns, end_ns), accelerometer first, as phones send them.
inline nlohmann::json batch_json(const core::SimulatedWalk& walk, std::int64_t seq,
                                 std::int64_t begin_ns, std::int64_t end_ns) {
  nlohmann::json batch = {{"seq", seq},
                          {"accelerometer", nlohmann::json::array()},
                          {"gyroscope", nlohmann::json::array()}};
  const auto add = [&](const std::vector<core::Sample>& samples, const char* key) {
    for (const core::Sample& s : samples) {
      if (s.t_ns >= begin_ns && s.t_ns < end_ns) {
        batch[key].push_back({s.t_ns, s.value.x(), s.value.y(), s.value.z()});
      }
    }
  };
  add(walk.accelerometer, "accelerometer");
  add(walk.gyroscope, "gyroscope");
  return batch;
}

// One-second batches covering the whole walk.
inline std::vector<nlohmann::json> one_second_batches(const core::SimulatedWalk& walk) {
  std::vector<nlohmann::json> batches;
  const std::int64_t end_ns =
      std::max(walk.accelerometer.back().t_ns, walk.gyroscope.back().t_ns) + 1;
  std::int64_t seq = 0;
  for (std::int64_t begin = 0; begin < end_ns; begin += 1'000'000'000, ++seq) {
    batches.push_back(batch_json(walk, seq, begin, begin + 1'000'000'000));
  }
  return batches;
}

// The samples (an accelerometer's) as phyphox exports "Acceleration with g": quoted header,
// E-notation, the absolute value last.
inline std::string phyphox_acceleration_csv(const std::vector<core::Sample>& samples) {
  std::string csv =
      "\"Time (s)\",\"Acceleration x (m/s^2)\",\"Acceleration y (m/s^2)\","
      "\"Acceleration z (m/s^2)\",\"Absolute acceleration (m/s^2)\"\n";
  for (const core::Sample& sample : samples) {
    char row[160];
    std::snprintf(row, sizeof row, "%.9E,%.9E,%.9E,%.9E,%.9E\n", core::ns_to_s(sample.t_ns),
                  sample.value.x(), sample.value.y(), sample.value.z(), sample.value.norm());
    csv += row;
  }
  return csv;
}

// The API mounted on a router over a real SQLite file, called without sockets.
class ServiceTest : public ::testing::Test {
 protected:
  void SetUp() override { open(""); }

  void open(const std::string& keys_text) {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = std::filesystem::temp_directory_path() /
           (std::string("pedonav_api_") + info->test_suite_name() + "_" + info->name() + "_" +
            std::to_string(getpid()));
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    reopen(keys_text);
  }

  void reopen(const std::string& keys_text) {
    router_.reset();
    push_.reset();
    sessions_.reset();
    store_.reset();
    store_ = storage::open_sqlite_store((dir_ / "test.db").string());
    keys_ = ApiKeys::parse(keys_text);
    sessions_ = std::make_unique<service::SessionService>(*store_, limits_,
                                                          [] { return 1'700'000'000'000; });
    router_ = std::make_unique<Router>();
    push_ = std::make_unique<service::PushService>(
        *store_, *sessions_, [this] { return now_ms_; }, std::chrono::minutes(2),
        [this] { return push_idle_ms_.load(); });
    tickets_ = std::make_shared<ReadTickets>(ReadTicketSettings{}, [this] { return ticket_now_; });
    mount_routes(*router_, {*sessions_, *push_, metrics_, keys_, [this] { return store_->ping(); }},
                 tickets_);
  }

  void TearDown() override {
    router_.reset();
    push_.reset();
    sessions_.reset();
    store_.reset();
    std::filesystem::remove_all(dir_);
  }

  Response call(const std::string& method, const std::string& path, const std::string& body = "",
                const std::string& key = "", const std::string& content_type = "application/json") {
    Request request;
    request.method = method;
    const std::size_t question = path.find('?');
    request.path = path.substr(0, question);
    if (question != std::string::npos) {
      std::string query = path.substr(question + 1);
      while (!query.empty()) {
        const std::size_t amp = query.find('&');
        const std::string pair = query.substr(0, amp);
        const std::size_t eq = pair.find('=');
        request.query.emplace(pair.substr(0, eq),
                              eq == std::string::npos ? "" : pair.substr(eq + 1));
        query = amp == std::string::npos ? "" : query.substr(amp + 1);
      }
    }
    request.body = body;
    request.content_type = content_type;
    if (!key.empty()) request.headers["authorization"] = "Bearer " + key;
    return handle(request);
  }

  // The router's answer to a request the test built itself (an upload's parts, another media
  // type), logged as call()'s are.
  Response handle(const Request& request, std::string* route = nullptr) {
    Response response = router_->handle(request, route);
    log_response(request, response);
    return response;
  }

  // With PEDONAV_RESPONSE_LOG set, every response is appended to that file as one JSON line, for
  // tests/openapi/validate_responses.mjs to check against the OpenAPI document (ctest
  // openapi_responses). One write per line, O_APPEND: parallel test processes never interleave.
  // An event stream is logged without its events (reading them here would wait for the session).
  static void log_response(const Request& request, const Response& response) {
    const char* path = std::getenv("PEDONAV_RESPONSE_LOG");
    if (path == nullptr) return;
    const std::string line = nlohmann::json({{"method", request.method},
                                             {"path", request.path},
                                             {"status", response.status},
                                             {"content_type", response.content_type},
                                             {"body", response.body}})
                                 .dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) +
                             "\n";
    const int fd = ::open(path, O_WRONLY | O_CREAT | O_APPEND, 0644);
    if (fd < 0) return;
    [[maybe_unused]] const ssize_t written = ::write(fd, line.data(), line.size());
    ::close(fd);
  }

  nlohmann::json call_json(const std::string& method, const std::string& path,
                           const nlohmann::json& body = nullptr, int expected_status = 200,
                           const std::string& key = "") {
    const Response response = call(method, path, body.is_null() ? "" : body.dump(), key);
    EXPECT_EQ(response.status, expected_status) << method << " " << path << ": " << response.body;
    return response.body.empty() ? nlohmann::json() : nlohmann::json::parse(response.body);
  }

  std::string create(const nlohmann::json& body = nlohmann::json::object(),
                     const std::string& key = "") {
    return call_json("POST", "/v1/sessions", body, 201, key)["id"].get<std::string>();
  }

  std::filesystem::path dir_;
  service::ServiceLimits limits_;
  Metrics metrics_;
  ApiKeys keys_;
  std::unique_ptr<storage::Store> store_;
  std::unique_ptr<service::SessionService> sessions_;
  std::unique_ptr<service::PushService> push_;
  std::int64_t now_ms_ = 1'700'000'000'000;           // the push service's clock: tests move it
  std::atomic<std::int64_t> push_idle_ms_ = 0;        // its idle clock (monotonic): tests move it
  std::chrono::steady_clock::time_point ticket_now_;  // the read tickets' clock: tests move it
  std::shared_ptr<ReadTickets> tickets_;
  std::unique_ptr<Router> router_;
};

}  // namespace pedonav::api
