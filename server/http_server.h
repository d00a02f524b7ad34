#pragma once

#include <memory>
#include <string>

#include "api/metrics.h"
#include "api/router.h"
#include "server/serve_config.h"

namespace httplib {
class Server;
}

namespace pedonav::server {

// The cpp-httplib adapter: turns httplib requests into api::Request (reading bodies through a
// ContentReader that counts bytes after inflating, so chunked and gzip bodies obey the limits),
// serves web/ at /, streams Server-Sent Events, writes one access-log line per request, and maps
// anything that escapes to a 500 without internal detail.
class HttpServer {
 public:
  HttpServer(const ServeConfig& config, const api::Router& router, api::Metrics& metrics);
  ~HttpServer();
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  bool valid() const;  // false when the TLS certificate or key could not be loaded
  // Binds host:port (0 = any free port); returns the port, or -1.
  int bind(const std::string& host, int port);
  // Serves until stop(); in-flight requests finish first.
  bool listen();
  void stop();
  bool is_running() const;

 private:
  ServeConfig config_;
  const api::Router& router_;
  api::Metrics& metrics_;
  std::unique_ptr<httplib::Server> server_;
};

}  // namespace pedonav::server
