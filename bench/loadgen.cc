// Load generator: simulated phones posting sensor batches to pedonav over keep-alive HTTP/1.1,
// from one epoll thread. Reports samples/s accepted, batch latency p50/p99 and errors.
//
//   throughput: N connections posting one-second batches back to back
//     pedonav_loadgen --connections 64 --duration 10
//   capacity: N phones at real rates, one batch a second each
//     pedonav_loadgen --phones 5000 --duration 30
//   the same load on a hello-world handler of the same server adapter:
//     pedonav_loadgen --connections 64 --duration 10 --target hello
//   with --per-second, the latencies of each second's batches too (joining against steady):
//     pedonav_loadgen --phones 3000 --duration 15 --per-second
//   trajectory GETs of a session fed an hour of one-second batches:
//     pedonav_loadgen --trajectory-hours 1
//
// The server runs in this process (--target pedonav|hello, a temporary SQLite file), or elsewhere
// (--connect PORT on 127.0.0.1). Every request loop is bounded by --duration.
#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/epoll.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <queue>
#include <string>
#include <thread>
#include <vector>

#include "api/api_keys.h"
#include "api/metrics.h"
#include "api/router.h"
#include "api/routes.h"
#include "bench/batch_template.h"
#include "server/http_server.h"
#include "service/session_service.h"
#include "storage/store.h"

namespace {

using Clock = std::chrono::steady_clock;
using pedonav::bench::BatchTemplate;

struct Options {
  int connections = 64;  // throughput mode
  int phones = 0;        // capacity mode when > 0
  double duration_s = 10;
  double rate_hz = 100;  // per sensor
  std::string target = "pedonav";
  int connect_port = 0;
  std::size_t server_threads = 0;  // 0: pedonav serve's default
  double trajectory_hours = 0.0;   // > 0: time trajectory GETs of a session this long
  bool per_second = false;         // also one line per second of load, by when batches were sent
};

// A server in this process: the full pedonav API or a hello-world route on the same adapter.
class InProcessServer {
 public:
  InProcessServer(const std::string& target, std::size_t threads) {
    dir_ = std::filesystem::temp_directory_path() / ("pedonav_loadgen_" + std::to_string(getpid()));
    std::filesystem::create_directories(dir_);
    pedonav::server::ServeConfig config;
    config.access_log = false;
    config.threads = threads;
    if (target == "hello") {
      router_.add("POST", "/v1/sessions", [](const pedonav::api::Request&) {
        return pedonav::api::Response::json(201, R"({"id":"hello"})");
      });
      router_.add("POST", "/v1/sessions/([A-Za-z0-9_-]+)/batches",
                  [](const pedonav::api::Request& request) {
                    return pedonav::api::Response::json(
                        200, "{\"received_bytes\":" + std::to_string(request.body.size()) + "}");
                  });
    } else {
      store_ = pedonav::storage::open_sqlite_store((dir_ / "load.db").string());
      sessions_ = std::make_unique<pedonav::service::SessionService>(
          *store_, pedonav::service::ServiceLimits{}, [] {
            return std::chrono::duration_cast<std::chrono::milliseconds>(
                       std::chrono::system_clock::now().time_since_epoch())
                .count();
          });
      push_ = std::make_unique<pedonav::service::PushService>(
          *store_, *sessions_, [] { return std::int64_t{0}; }, std::chrono::minutes(2));
      pedonav::api::mount_routes(
          router_, {*sessions_, *push_, metrics_, keys_, [this] { return store_->ping(); }});
    }
    server_ = std::make_unique<pedonav::server::HttpServer>(config, router_, metrics_);
    port_ = server_->bind("127.0.0.1", 0);
    thread_ = std::thread([this] { server_->listen(); });
    while (!server_->is_running()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  ~InProcessServer() {
    if (sessions_) sessions_->shutdown();
    server_->stop();
    thread_.join();
    server_.reset();
    sessions_.reset();
    store_.reset();
    std::filesystem::remove_all(dir_);
  }
  int port() const { return port_; }

 private:
  std::filesystem::path dir_;
  pedonav::api::ApiKeys keys_;
  pedonav::api::Metrics metrics_;
  pedonav::api::Router router_;
  std::unique_ptr<pedonav::storage::Store> store_;
  std::unique_ptr<pedonav::service::SessionService> sessions_;
  std::unique_ptr<pedonav::service::PushService> push_;
  std::unique_ptr<pedonav::server::HttpServer> server_;
  int port_ = -1;
  std::thread thread_;
};

struct Connection {
  int fd = -1;
  std::string session_path;
  std::int64_t seq = 0;
  std::string out;
  std::size_t written = 0;
  std::string in;
  bool in_flight = false;
  Clock::time_point sent_at;
  Clock::time_point next_send;
};

int connect_to(int port) {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_port = htons(static_cast<std::uint16_t>(port));
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (connect(fd, reinterpret_cast<sockaddr*>(&address), sizeof address) != 0) {
    close(fd);
    return -1;
  }
  const int one = 1;
  setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
  return fd;
}

// One blocking request on a connection of its own (setup only).
std::string blocking_post(int port, const std::string& path, const std::string& body) {
  const int fd = connect_to(port);
  if (fd < 0) return "";
  const std::string request = "POST " + path +
                              " HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: "
                              "application/json\r\nConnection: close\r\nContent-Length: " +
                              std::to_string(body.size()) + "\r\n\r\n" + body;
  if (write(fd, request.data(), request.size()) < 0) {
    close(fd);
    return "";
  }
  std::string response;
  char buffer[4096];
  for (ssize_t n; (n = read(fd, buffer, sizeof buffer)) > 0;) {
    response.append(buffer, static_cast<std::size_t>(n));
  }
  close(fd);
  const std::size_t body_at = response.find("\r\n\r\n");
  return body_at == std::string::npos ? "" : response.substr(body_at + 4);
}

// A complete response at the front of `in`: its status and length, or status 0 when incomplete.
std::pair<int, std::size_t> parse_response(const std::string& in) {
  const std::size_t header_end = in.find("\r\n\r\n");
  if (header_end == std::string::npos) return {0, 0};
  const int status = std::atoi(in.c_str() + 9);
  std::size_t length = 0;
  const std::size_t at = in.find("Content-Length: ");
  // Read in place: copying the rest of the buffer on every read of a ~1 MB body made the client
  // quadratic in the body's size, and its time was counted as the server's.
  if (at != std::string::npos && at < header_end)
    length = std::strtoul(in.c_str() + at + 16, nullptr, 10);
  if (in.size() < header_end + 4 + length) return {0, 0};
  return {status, header_end + 4 + length};
}

// Sends a request on a blocking keep-alive connection and reads the whole response.
struct BlockingConnection {
  int fd;
  std::string in;

  std::pair<int, std::string> request(const std::string& method, const std::string& path,
                                      const std::string& body) {
    const std::string text =
        method + " " + path + " HTTP/1.1\r\nHost: 127.0.0.1\r\n" +
        "Content-Type: application/json\r\nContent-Length: " + std::to_string(body.size()) +
        "\r\n\r\n" + body;
    for (std::size_t written = 0; written < text.size();) {
      const ssize_t n = write(fd, text.data() + written, text.size() - written);
      if (n <= 0) return {0, ""};
      written += static_cast<std::size_t>(n);
    }
    char buffer[65536];
    while (true) {
      const auto [status, length] = parse_response(in);
      if (status != 0) {
        std::string response = in.substr(0, length);
        in.erase(0, length);
        return {status, response};
      }
      const ssize_t n = read(fd, buffer, sizeof buffer);
      if (n <= 0) return {0, ""};
      in.append(buffer, static_cast<std::size_t>(n));
    }
  }
};

double percentile(std::vector<double>& values, double p);

// Feeds one session `hours` of batches, then times trajectory GETs of all its steps.
int time_trajectory(int port, const BatchTemplate& batch, double hours) {
  BlockingConnection connection{connect_to(port), ""};
  const auto [created_status, created] = connection.request("POST", "/v1/sessions", "{}");
  const std::size_t id_at = created.find("\"id\":\"");
  if (created_status != 201 || id_at == std::string::npos) return 1;
  const std::string id = created.substr(id_at + 6, created.find('"', id_at + 6) - id_at - 6);
  const auto batches = static_cast<std::int64_t>(hours * 3600.0);
  for (std::int64_t seq = 0; seq < batches; ++seq) {
    if (connection.request("POST", "/v1/sessions/" + id + "/batches", batch.body(seq)).first !=
        200) {
      return 1;
    }
  }
  std::vector<double> latencies_ms;
  std::size_t bytes = 0;
  for (int i = 0; i < 200; ++i) {
    const Clock::time_point start = Clock::now();
    const auto [status, response] =
        connection.request("GET", "/v1/sessions/" + id + "/trajectory", "");
    latencies_ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - start).count());
    if (status != 200) return 1;
    bytes = response.size();
  }
  close(connection.fd);
  const double p50 = percentile(latencies_ms, 0.5);
  const double p99 = percentile(latencies_ms, 0.99);
  std::printf(
      "{\"mode\":\"trajectory\",\"session_hours\":%.1f,\"response_bytes\":%zu,"
      "\"p50_ms\":%.2f,\"p99_ms\":%.2f}\n",
      hours, bytes, p50, p99);
  return 0;
}

double percentile(std::vector<double>& values, double p) {
  if (values.empty()) return 0.0;
  const auto k = static_cast<std::size_t>(p * static_cast<double>(values.size() - 1));
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(k), values.end());
  return values[k];
}

}  // namespace

int main(int argc, char** argv) {
  Options options;
  CLI::App app{"pedonav load generator"};
  app.add_option("--connections", options.connections,
                 "Throughput mode: connections posting back to back");
  app.add_option("--phones", options.phones, "Capacity mode: phones at one batch per second");
  app.add_option("--duration", options.duration_s, "Seconds of load");
  app.add_option("--rate", options.rate_hz, "Samples per second per sensor");
  app.add_option("--target", options.target, "In-process server: pedonav or hello")
      ->check(CLI::IsMember({"pedonav", "hello"}));
  app.add_option("--connect", options.connect_port, "Port of a server on 127.0.0.1 instead");
  app.add_option("--server-threads", options.server_threads,
                 "In-process server: requests served at once");
  app.add_option("--trajectory-hours", options.trajectory_hours,
                 "Time trajectory GETs of a session this many hours long");
  app.add_flag("--per-second", options.per_second,
               "Also print the latencies of the batches sent in each second of the load");
  CLI11_PARSE(app, argc, argv);

  const bool capacity = options.phones > 0;
  const int count = capacity ? options.phones : options.connections;
  rlimit files{};
  getrlimit(RLIMIT_NOFILE, &files);
  files.rlim_cur = files.rlim_max;
  setrlimit(RLIMIT_NOFILE, &files);

  std::unique_ptr<InProcessServer> local;
  int port = options.connect_port;
  if (port == 0) {
    const std::size_t threads = options.server_threads > 0 ? options.server_threads
                                                           : pedonav::server::ServeConfig{}.threads;
    local = std::make_unique<InProcessServer>(options.target, threads);
    port = local->port();
  }
  const BatchTemplate batch(options.rate_hz);
  if (options.trajectory_hours > 0.0) return time_trajectory(port, batch, options.trajectory_hours);
  std::fprintf(stderr, "%s: %d %s, %zu samples per batch, port %d\n",
               capacity ? "capacity" : "throughput", count, capacity ? "phones" : "connections",
               batch.samples(), port);

  const int epoll = epoll_create1(0);
  std::vector<Connection> connections(static_cast<std::size_t>(count));
  for (int i = 0; i < count; ++i) {
    Connection& c = connections[static_cast<std::size_t>(i)];
    const std::string created = blocking_post(port, "/v1/sessions", "{}");
    const nlohmann::json session = nlohmann::json::parse(created, nullptr, false);
    if (session.is_discarded() || !session.contains("id")) {
      std::fprintf(stderr, "cannot create session %d: %s\n", i, created.c_str());
      return 1;
    }
    c.session_path = "/v1/sessions/" + session["id"].get<std::string>() + "/batches";
    // Opened one by one between the creations, as phones join over time.
    c.fd = connect_to(port);
    if (c.fd < 0) {
      std::fprintf(stderr, "cannot connect %d\n", i);
      return 1;
    }
    fcntl(c.fd, F_SETFL, fcntl(c.fd, F_GETFL) | O_NONBLOCK);
    epoll_event event{EPOLLIN | EPOLLOUT | EPOLLET, {.u64 = static_cast<std::uint64_t>(i)}};
    epoll_ctl(epoll, EPOLL_CTL_ADD, c.fd, &event);
  }
  const Clock::time_point load_start = Clock::now();
  for (int i = 0; i < count; ++i) {  // phones are spread evenly over the second
    connections[static_cast<std::size_t>(i)].next_send =
        load_start + std::chrono::microseconds(capacity ? 1'000'000LL * i / count : 0);
  }
  const Clock::time_point end = load_start + std::chrono::duration_cast<Clock::duration>(
                                                 std::chrono::duration<double>(options.duration_s));
  std::vector<double> latencies_ms;
  // By the second of the load the batch was sent in: the phones' first batches (each session's
  // state is built then) apart from the steady state.
  std::vector<std::vector<double>> latencies_by_second_ms(
      static_cast<std::size_t>(std::ceil(options.duration_s)) + 1);
  std::uint64_t errors = 0;
  std::uint64_t accepted_samples = 0;
  std::vector<epoll_event> events(1024);

  const auto send = [&](Connection& c) {
    const std::string body = batch.body(c.seq);
    c.out = "POST " + c.session_path +
            " HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: "
            "application/json\r\nContent-Length: " +
            std::to_string(body.size()) + "\r\n\r\n" + body;
    c.written = 0;
    c.in_flight = true;
    c.sent_at = Clock::now();
  };
  const auto flush = [&](Connection& c) {
    while (c.written < c.out.size()) {
      const ssize_t n = write(c.fd, c.out.data() + c.written, c.out.size() - c.written);
      if (n <= 0) return;
      c.written += static_cast<std::size_t>(n);
    }
  };
  std::size_t in_flight = 0;
  // Phones due to send, soonest first: each wakeup looks only at those whose time has come.
  using Due = std::pair<Clock::time_point, std::size_t>;
  std::priority_queue<Due, std::vector<Due>, std::greater<>> due;
  for (std::size_t i = 0; i < connections.size(); ++i) due.emplace(connections[i].next_send, i);
  const Clock::time_point give_up = end + std::chrono::seconds(10);  // answers still missing then
  while (Clock::now() < give_up) {
    const Clock::time_point now = Clock::now();
    // Sends due within the next millisecond go now: epoll_wait's timeout is in milliseconds, and
    // waiting 0 ms for a send 0.2 ms away would spin.
    const Clock::time_point horizon = now + std::chrono::milliseconds(1);
    while (!due.empty() && due.top().first <= horizon && now < end) {
      Connection& c = connections[due.top().second];
      due.pop();
      if (c.fd < 0) continue;
      send(c);
      ++in_flight;
      flush(c);
    }
    if (now >= end && in_flight == 0) break;
    const Clock::time_point next_due = due.empty() ? end : std::min(end, due.top().first);
    const auto wait_ms = std::max<std::int64_t>(
        1, std::chrono::duration_cast<std::chrono::milliseconds>(next_due - Clock::now()).count());
    const int ready = epoll_wait(epoll, events.data(), static_cast<int>(events.size()),
                                 static_cast<int>(std::min<std::int64_t>(wait_ms, 100)));
    for (int e = 0; e < ready; ++e) {
      Connection& c = connections[events[static_cast<std::size_t>(e)].data.u64];
      if (c.in_flight) flush(c);
      char buffer[16384];
      ssize_t n = 0;
      while ((n = read(c.fd, buffer, sizeof buffer)) > 0) {
        c.in.append(buffer, static_cast<std::size_t>(n));
      }
      if (n == 0 && parse_response(c.in).first == 0) {
        // The server closed the connection: the batch in flight is lost; reconnect.
        epoll_ctl(epoll, EPOLL_CTL_DEL, c.fd, nullptr);
        close(c.fd);
        c.in.clear();
        if (c.in_flight) {
          ++errors;
          --in_flight;
          c.in_flight = false;
          c.next_send = capacity ? c.next_send + std::chrono::seconds(1) : Clock::now();
          due.emplace(c.next_send,
                      static_cast<std::size_t>(events[static_cast<std::size_t>(e)].data.u64));
        }
        c.fd = connect_to(port);
        if (c.fd >= 0) {
          fcntl(c.fd, F_SETFL, fcntl(c.fd, F_GETFL) | O_NONBLOCK);
          epoll_event again{EPOLLIN | EPOLLOUT | EPOLLET,
                            {.u64 = events[static_cast<std::size_t>(e)].data.u64}};
          epoll_ctl(epoll, EPOLL_CTL_ADD, c.fd, &again);
        }
        continue;
      }
      const auto [status, length] = parse_response(c.in);
      if (status == 0 || !c.in_flight) continue;
      c.in.erase(0, length);
      c.in_flight = false;
      --in_flight;
      const Clock::time_point done = Clock::now();
      latencies_ms.push_back(std::chrono::duration<double, std::milli>(done - c.sent_at).count());
      if (options.per_second) {
        const auto second = static_cast<std::size_t>(
            std::max(0.0, std::chrono::duration<double>(c.sent_at - load_start).count()));
        latencies_by_second_ms[std::min(second, latencies_by_second_ms.size() - 1)].push_back(
            latencies_ms.back());
      }
      if (status == 200) {
        accepted_samples += batch.samples();
      } else {
        ++errors;
      }
      ++c.seq;
      c.next_send = capacity ? c.next_send + std::chrono::seconds(1) : done;
      due.emplace(c.next_send,
                  static_cast<std::size_t>(events[static_cast<std::size_t>(e)].data.u64));
    }
  }
  errors += in_flight;  // never answered
  const double elapsed_s = std::chrono::duration<double>(Clock::now() - load_start).count();
  for (Connection& c : connections) close(c.fd);
  close(epoll);

  if (options.per_second) {
    for (std::size_t second = 0; second < latencies_by_second_ms.size(); ++second) {
      std::vector<double>& sent = latencies_by_second_ms[second];
      if (sent.empty()) continue;
      std::printf(
          "{\"second\":%zu,\"batches\":%zu,\"p50_ms\":%.2f,\"p99_ms\":%.2f,"
          "\"max_ms\":%.2f}\n",
          second, sent.size(), percentile(sent, 0.50), percentile(sent, 0.99),
          *std::max_element(sent.begin(), sent.end()));
    }
  }
  const std::size_t requests = latencies_ms.size();
  const double p50 = percentile(latencies_ms, 0.50);
  const double p99 = percentile(latencies_ms, 0.99);
  const double max =
      latencies_ms.empty() ? 0.0 : *std::max_element(latencies_ms.begin(), latencies_ms.end());
  std::printf(
      "{\"mode\":\"%s\",\"target\":\"%s\",\"clients\":%d,\"seconds\":%.1f,\"batches\":%zu,"
      "\"samples_per_s\":%.0f,\"batches_per_s\":%.0f,\"p50_ms\":%.2f,\"p99_ms\":%.2f,"
      "\"max_ms\":%.2f,\"errors\":%llu}\n",
      capacity ? "capacity" : "throughput",
      options.connect_port ? "external" : options.target.c_str(), count, elapsed_s, requests,
      static_cast<double>(accepted_samples) / elapsed_s, static_cast<double>(requests) / elapsed_s,
      p50, p99, max, static_cast<unsigned long long>(errors));
  return errors == 0 ? 0 : 1;
}
