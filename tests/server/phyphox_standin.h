#pragma once

// A stand-in for a phone running phyphox with "Allow remote access" (phyphox itself cannot run
// here): it serves a recording through the same API, /config, /get, /control and /time, as if
// the phone were measuring it. Each /get reveals `reveal_per_get_s` more seconds of the recording;
// once all of it is revealed the status says the phone stopped measuring. Like the phone, the x
// column of a sensor may hold one sample more than the others (appended while the others were
// read), `take_offline` closes the listening socket for a while (the phone leaving the Wi-Fi), and
// every answer closes its connection.
#include <algorithm>
#include <array>
#include <chrono>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "core/sample.h"
#include "tests/server/http_client.h"

namespace pedonav::testing {

struct PhyphoxSensor {
  std::string prefix;  // "acc" → accX, accY, accZ, acc_time
  std::string source;  // /config's input source: "accelerometer", "gyroscope"
  std::vector<core::Sample> samples;
};

class PhyphoxStandin {
 public:
  PhyphoxStandin(std::string title, std::vector<PhyphoxSensor> sensors, double reveal_per_get_s)
      : title_(std::move(title)),
        sensors_(std::move(sensors)),
        reveal_per_get_s_(reveal_per_get_s) {
    for (const PhyphoxSensor& sensor : sensors_) {
      if (!sensor.samples.empty()) {
        end_s_ = std::max(end_s_, core::ns_to_s(sensor.samples.back().t_ns));
      }
    }
    start(0);
  }
  ~PhyphoxStandin() { stop(); }

  int port() const { return port_; }
  std::string url() const { return "http://127.0.0.1:" + std::to_string(port_); }
  int gets() const {
    std::lock_guard lock(mutex_);
    return gets_;
  }

  // After the get_number-th /get the phone is unreachable for `offline` (then listens again on the
  // same port, as phyphox does when the phone is back).
  void go_offline_after(int get_number, std::chrono::milliseconds offline) {
    std::lock_guard lock(mutex_);
    offline_after_get_ = get_number;
    offline_ = offline;
  }

 private:
  void start(int port) {
    server_ = std::make_unique<httplib::Server>();
    server_->set_keep_alive_max_count(1);  // phyphox: one request per connection
    server_->Get("/config", [this](const httplib::Request&, httplib::Response& res) {
      res.set_content(config().dump(), "application/json");
    });
    server_->Get("/time", [](const httplib::Request&, httplib::Response& res) {
      res.set_content(R"([{"event": "START", "experimentTime": 0, "systemTime": 1700000000.0}])",
                      "application/json");
    });
    server_->Get("/control", [](const httplib::Request&, httplib::Response& res) {
      res.set_content(R"({"result": true})", "application/json");
    });
    server_->Get("/get", [this](const httplib::Request& req, httplib::Response& res) {
      res.set_content(get(req).dump(), "application/json");
    });
    port_ = port == 0 ? server_->bind_to_any_port("127.0.0.1") : port;
    if (port != 0) server_->bind_to_port("127.0.0.1", port);
    thread_ = std::thread([this] { server_->listen_after_bind(); });
    while (!server_->is_running()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }

  void stop() {
    if (offline_thread_.joinable()) offline_thread_.join();
    std::lock_guard restart(restart_mutex_);
    if (server_) server_->stop();
    if (thread_.joinable()) thread_.join();
  }

  nlohmann::json config() const {
    nlohmann::json buffers = nlohmann::json::array();
    nlohmann::json inputs = nlohmann::json::array();
    for (const PhyphoxSensor& sensor : sensors_) {
      const std::string& p = sensor.prefix;
      for (const std::string& name : {p + "X", p + "Y", p + "Z", p + "_time"}) {
        buffers.push_back({{"name", name}, {"size", 0}});
      }
      inputs.push_back(
          {{"source", sensor.source},
           {"outputs",
            {{{"x", p + "X"}}, {{"y", p + "Y"}}, {{"z", p + "Z"}}, {{"t", p + "_time"}}}}});
    }
    return {{"crc32", "5a4d3c2b"},       {"title", title_},    {"localTitle", title_},
            {"category", "Raw Sensors"}, {"buffers", buffers}, {"inputs", inputs}};
  }

  // "12.5|acc_time", "12.5" or "full": the time after which values are asked for.
  static double after_s(const std::string& value) {
    if (value.empty() || value.starts_with("full")) return -1e300;
    return std::stod(value.substr(0, value.find('|')));
  }

  nlohmann::json get(const httplib::Request& req) {
    std::lock_guard lock(mutex_);
    ++gets_;
    const double revealed_s = reveal_per_get_s_ * gets_;
    nlohmann::json buffer = nlohmann::json::object();
    for (const PhyphoxSensor& sensor : sensors_) {
      const std::string& p = sensor.prefix;
      if (!req.has_param(p + "_time")) continue;
      const double after = after_s(req.get_param_value(p + "_time"));
      std::array<nlohmann::json, 4> columns;
      for (nlohmann::json& column : columns) column = nlohmann::json::array();
      for (const core::Sample& sample : sensor.samples) {
        const double t_s = core::ns_to_s(sample.t_ns);
        if (t_s <= after) continue;
        if (t_s > revealed_s) {  // not measured yet, but x runs one sample ahead
          columns[0].push_back(sample.value.x());
          break;
        }
        columns[0].push_back(sample.value.x());
        columns[1].push_back(sample.value.y());
        columns[2].push_back(sample.value.z());
        columns[3].push_back(t_s);
      }
      const std::array<std::string, 4> names = {p + "X", p + "Y", p + "Z", p + "_time"};
      for (std::size_t i = 0; i < 4; ++i) {
        if (req.has_param(names[i]))
          buffer[names[i]] = {{"size", 0}, {"updateMode", "partial"}, {"buffer", columns[i]}};
      }
    }
    if (gets_ == offline_after_get_) take_offline();
    return {{"buffer", buffer},
            {"status",
             {{"session", "3f2a9c"},
              {"measuring", revealed_s < end_s_ + reveal_per_get_s_},
              {"timedRun", false},
              {"countDown", 0}}}};
  }

  // From a handler: another thread closes the socket, waits, and listens again on the same port.
  void take_offline() {
    offline_thread_ = std::thread([this, offline = offline_] {
      std::lock_guard restart(restart_mutex_);
      std::this_thread::sleep_for(std::chrono::milliseconds(20));  // let this answer go out
      server_->stop();
      thread_.join();
      std::this_thread::sleep_for(offline);
      start(port_);
    });
  }

  std::string title_;
  std::vector<PhyphoxSensor> sensors_;
  double reveal_per_get_s_;
  double end_s_ = 0.0;
  mutable std::mutex mutex_;
  std::mutex restart_mutex_;
  int gets_ = 0;
  int offline_after_get_ = -1;
  std::chrono::milliseconds offline_{0};
  std::unique_ptr<httplib::Server> server_;
  std::thread thread_;
  std::thread offline_thread_;
  int port_ = -1;
};

}  // namespace pedonav::testing
