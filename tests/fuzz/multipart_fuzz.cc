// The multipart upload through the real HTTP adapter (server/http_server.h): the input is the body
// of POST /v1/sessions/upload/recording?format=auto with Content-Type multipart/form-data;
// boundary=fuzzboundary, sent over a loopback socket to the server, started once per process
// over SQLite on a scratch file. cpp-httplib splits the parts, the route imports them (CSV
// accelerometer and gyroscope parts, or one recording part whose format is detected), and no
// answer may be a 5xx, whatever bytes the parts hold. The session is created before and deleted
// after each input.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <thread>

#include "api/api_keys.h"
#include "api/metrics.h"
#include "api/router.h"
#include "api/routes.h"
#include "server/http_server.h"
#include "service/session_service.h"
#include "storage/store.h"
#include "tests/fuzz/fuzz_checks.h"
#include "tests/fuzz/fuzz_files.h"

namespace pedonav::fuzz {
namespace {

constexpr const char* kSessionId = "upload";
constexpr int kReset = -1;

// The server of tests/server/live_server.h, on a loopback port chosen by the OS.
struct Server {
  Server()
      : config([] {
          server::ServeConfig c;
          c.access_log = false;
          c.threads = 2;
          return c;
        }()),
        store(storage::open_sqlite_store((scratch_dir() / "multipart.db").string())),
        sessions(*store,
                 service::ServiceLimits{.max_samples_per_batch = config.max_samples_per_batch,
                                        .max_sessions_per_owner = config.max_sessions_per_key,
                                        .upload_batch_samples = 1000},
                 [] { return 1'700'000'000'000; }),
        push(
            *store, sessions, [] { return 1'700'000'000'000; }, std::chrono::minutes(2)) {
    api::mount_routes(router, {sessions, push, metrics, keys, [this] { return store->ping(); }});
    http = std::make_unique<server::HttpServer>(config, router, metrics);
    port = http->bind("127.0.0.1", 0);
    require(port > 0, "cannot bind a loopback port");
    std::thread([this] { http->listen(); }).detach();  // serves until the process exits
    while (!http->is_running()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }

  // A new connection to the server. At ~400 connections a second the server's closed ones wait
  // 60 s in TIME_WAIT and can take every loopback port of the 28k ephemeral range: connect then
  // fails with EADDRNOTAVAIL, a limit of this harness, not a finding (one long run stopped so at
  // 378 k inputs). It waits for ports to free up instead, retries an interrupted connect, and
  // reports any other failure.
  int connect_to_server() const {
    sockaddr_in address{};
    address.sin_family = AF_INET;
    address.sin_port = htons(static_cast<std::uint16_t>(port));
    address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    for (int attempt = 0;; ++attempt) {
      const int fd = socket(AF_INET, SOCK_STREAM, 0);
      require(fd >= 0, "socket failed");
      if (connect(fd, reinterpret_cast<const sockaddr*>(&address), sizeof address) == 0) return fd;
      const int error = errno;
      close(fd);
      // EINTR: libFuzzer's timers interrupt a blocking connect now and then (the second long
      // run stopped so at 289,588 inputs); the attempt is abandoned and made again.
      require((error == EADDRNOTAVAIL || error == EINTR) && attempt < 600,
              ("connect failed: " + std::string(std::strerror(error))).c_str());
      if (error == EADDRNOTAVAIL) std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  }

  // Sends one request on a new connection and returns the response's status code: 0 when the
  // server closed the connection without one, kReset when it reset the connection. A server that
  // answers and closes before reading the whole body (a 400 for a malformed part, a 413) resets
  // it, and the reset may discard the answer before it is read: not a finding.
  int send(const std::string& request) const {
    const int fd = connect_to_server();
    for (std::size_t sent = 0; sent < request.size();) {
      const ssize_t n = ::send(fd, request.data() + sent, request.size() - sent, MSG_NOSIGNAL);
      if (n <= 0) break;  // the server may answer and close before reading everything
      sent += static_cast<std::size_t>(n);
    }
    std::string response;
    char buffer[4096];
    ssize_t n = 0;
    while ((n = recv(fd, buffer, sizeof buffer, 0)) > 0) {
      response.append(buffer, static_cast<std::size_t>(n));
    }
    const bool reset = n < 0 && errno == ECONNRESET;
    close(fd);
    if (!response.starts_with("HTTP/1.1 ") || response.size() < 12) return reset ? kReset : 0;
    return std::atoi(response.substr(9, 3).c_str());
  }

  server::ServeConfig config;
  api::ApiKeys keys;
  api::Metrics metrics;
  std::unique_ptr<storage::Store> store;
  service::SessionService sessions;
  service::PushService push;
  api::Router router;
  std::unique_ptr<server::HttpServer> http;
  int port = -1;
};

}  // namespace
}  // namespace pedonav::fuzz

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace pedonav;
  static fuzz::Server* server = new fuzz::Server();  // lives until exit, never destroyed
  const std::string_view body(reinterpret_cast<const char*>(data), size);
  server->sessions.create_session("", nlohmann::json::object(), std::string(fuzz::kSessionId));
  const std::string request = std::string("POST /v1/sessions/") + fuzz::kSessionId +
                              "/recording?format=auto HTTP/1.1\r\n"
                              "Host: 127.0.0.1\r\n"
                              "Connection: close\r\n"
                              "Content-Type: multipart/form-data; boundary=fuzzboundary\r\n"
                              "Content-Length: " +
                              std::to_string(size) + "\r\n\r\n" + std::string(body);
  // Now and then (7 times in 85,000 malformed uploads) the connection closes without an answer,
  // and never when the same input is sent again: a timing fault, open and recorded in
  // docs/reliability.md. An input is a finding when it goes unanswered twice.
  int status = server->send(request);
  if (status == 0) status = server->send(request);
  if (status == 0 || status >= 500) {
    std::fprintf(stderr, "the upload answered %d\n", status);
    std::abort();
  }
  server->sessions.delete_session("", fuzz::kSessionId);
  return 0;
}
