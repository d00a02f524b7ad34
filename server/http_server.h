#pragma once

#include <atomic>
#include <memory>
#include <optional>
#include <string>

#include "api/event_streams.h"
#include "api/metrics.h"
#include "api/router.h"
#include "server/connection_manager.h"
#include "server/serve_config.h"

namespace httplib {
class ContentReader;
struct Request;
struct Response;
class Server;
}  // namespace httplib

namespace pedonav::server {

class ManagedServer;

// The event streams' bounds of `config`, the total held to half the workers: streams can never
// take the whole pool, so batches and health checks always find a worker.
api::EventStreamSettings event_stream_settings(const ServeConfig& config);

// The cpp-httplib adapter: holds connections in a ConnectionManager (plain HTTP; a thread each
// under TLS), turns httplib requests into api::Request, refusing before any body is
// read what is malformed or ambiguous at the HTTP level (framing, headers, paths that are not
// clean UTF-8; docs/reliability.md lists each rule), reads bodies through a ContentReader that
// counts bytes after inflating (so chunked and gzip bodies obey the limits) and keeps an upload's
// parts by name, serves web/ at /, streams Server-Sent Events, writes one access-log line per
// request, answers every error as problem+json (also those httplib writes itself), closes a
// connection whose remaining bytes cannot be trusted, and maps anything that escapes to a 500
// without internal detail.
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
  // Plain HTTP only: under TLS each connection holds a thread of httplib's pool.
  std::optional<ConnectionCounts> connection_counts() const;

 private:
  void configure_transport();  // threads, timeouts, limits, socket options
  void install_guards();       // refusals before routing, httplib's own errors, exceptions
  void mount_web();            // web/ at /, /record
  void mount_api();            // every other path through the router
  // One request: its body read within its limit (or refused), routed, answered, counted, logged.
  void serve(const httplib::Request& req, httplib::Response& res,
             const httplib::ContentReader* reader);
  std::size_t body_limit(const httplib::Request& req) const;

  ServeConfig config_;
  const api::Router& router_;
  api::Metrics& metrics_;
  std::unique_ptr<httplib::Server> server_;
  ManagedServer* managed_ = nullptr;  // server_ without TLS
  int listen_fd_ = -1;
  std::atomic<std::size_t> uploads_in_memory_ = 0;  // being read or imported
};

}  // namespace pedonav::server
