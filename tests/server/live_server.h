#pragma once

#include <chrono>
#include <filesystem>
#include <memory>
#include <thread>

#include "api/api_keys.h"
#include "api/metrics.h"
#include "api/router.h"
#include "api/routes.h"
#include "server/http_server.h"
#include "service/session_service.h"
#include "storage/store.h"
#include "tests/server/http_client.h"

namespace pedonav::server {

// The real server on a loopback port chosen by the OS, over a real SQLite file, started and
// stopped in the test's scope.
class LiveServer {
 public:
  explicit LiveServer(const std::filesystem::path& db, ServeConfig config = {},
                      api::ApiKeys keys = {})
      : config_(std::move(config)), keys_(std::move(keys)) {
    config_.access_log = false;
    store_ = storage::open_sqlite_store(db.string());
    sessions_ = std::make_unique<service::SessionService>(
        *store_,
        service::ServiceLimits{.max_samples_per_batch = config_.max_samples_per_batch,
                               .max_sessions_per_owner = config_.max_sessions_per_key,
                               .upload_batch_samples = 1000},
        [] { return 1'700'000'000'000; });
    push_ = std::make_unique<service::PushService>(
        *store_, *sessions_, [] { return 1'700'000'000'000; }, std::chrono::minutes(2));
    api::mount_routes(router_,
                      {*sessions_, *push_, metrics_, keys_, [this] { return store_->ping(); }},
                      std::make_shared<api::ReadTickets>(), event_stream_settings(config_));
    server_ = std::make_unique<HttpServer>(config_, router_, metrics_);
    port_ = server_->bind("127.0.0.1", 0);
    thread_ = std::thread([this] { server_->listen(); });
    while (!server_->is_running()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }

  ~LiveServer() { stop(); }

  void stop() {
    if (!thread_.joinable()) return;
    sessions_->shutdown();
    server_->stop();
    thread_.join();
  }

  int port() const { return port_; }
  std::optional<ConnectionCounts> connection_counts() const { return server_->connection_counts(); }
  httplib::Client client() const {
    httplib::Client client("127.0.0.1", port_);
    client.set_keep_alive(true);
    client.set_tcp_nodelay(true);
    client.set_read_timeout(10);
    return client;
  }

 private:
  ServeConfig config_;
  api::ApiKeys keys_;
  api::Metrics metrics_;
  api::Router router_;
  std::unique_ptr<storage::Store> store_;
  std::unique_ptr<service::SessionService> sessions_;
  std::unique_ptr<service::PushService> push_;
  std::unique_ptr<HttpServer> server_;
  int port_ = -1;
  std::thread thread_;
};

}  // namespace pedonav::server
