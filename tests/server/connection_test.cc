// Connection handling of the real server on loopback (server/connection_manager.h): idle
// keep-alive connections, slow headers ("slowloris") and open event streams must not keep other
// clients from being answered; a full server answers 503 with Retry-After instead of hanging.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <thread>
#include <vector>

#include "core/simulator.h"
#include "tests/api/service_fixture.h"
#include "tests/server/live_server.h"

namespace pedonav::server {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

// A client socket of its own, kept open for as long as the test holds it.
class RawConnection {
 public:
  explicit RawConnection(int port) : fd_(::socket(AF_INET, SOCK_STREAM, 0)) {
    sockaddr_in address{};
    address.sin_family = AF_INET;
    address.sin_port = htons(static_cast<std::uint16_t>(port));
    address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    connected_ = ::connect(fd_, reinterpret_cast<const sockaddr*>(&address), sizeof address) == 0;
  }
  ~RawConnection() { ::close(fd_); }
  RawConnection(const RawConnection&) = delete;
  RawConnection& operator=(const RawConnection&) = delete;

  bool connected() const { return connected_; }
  bool send(std::string_view bytes) const {
    return ::send(fd_, bytes.data(), bytes.size(), MSG_NOSIGNAL) ==
           static_cast<ssize_t>(bytes.size());
  }
  // What arrives until `until` is in it, the server closes, or the timeout passes.
  std::string read_until(std::string_view until, std::chrono::milliseconds timeout) {
    const auto deadline = Clock::now() + timeout;
    while (received_.find(until) == std::string::npos) {
      const auto left =
          std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
      pollfd entry{fd_, POLLIN, 0};
      if (left.count() <= 0 || ::poll(&entry, 1, static_cast<int>(left.count())) <= 0) break;
      char chunk[4096];
      const ssize_t n = ::recv(fd_, chunk, sizeof chunk, 0);
      if (n <= 0) {
        closed_ = true;
        break;
      }
      received_.append(chunk, static_cast<std::size_t>(n));
    }
    return received_;
  }
  // The status of the response read so far (after read_until), 0 when none arrived.
  int status() const {
    return received_.starts_with("HTTP/1.1 ") ? std::stoi(received_.substr(9, 3)) : 0;
  }
  bool closed() const { return closed_; }
  void forget() { received_.clear(); }

 private:
  int fd_;
  bool connected_ = false;
  bool closed_ = false;
  std::string received_;
};

constexpr std::string_view kLivez = "GET /livez HTTP/1.1\r\nHost: t\r\n\r\n";
constexpr std::string_view kLivezEnd = "\"ok\"}";  // the last bytes of its answer

class ConnectionTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    // A thousand connections are two thousand descriptors here: client and server ends.
    rlimit files{};
    getrlimit(RLIMIT_NOFILE, &files);
    files.rlim_cur = files.rlim_max;
    setrlimit(RLIMIT_NOFILE, &files);
  }
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           (std::string("pedonav_connection_") + info->name() + "_" + std::to_string(getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // Opens n connections, each having sent `request`.
  static std::vector<std::unique_ptr<RawConnection>> open(int port, std::size_t n,
                                                          std::string_view request) {
    std::vector<std::unique_ptr<RawConnection>> connections;
    for (std::size_t i = 0; i < n; ++i) {
      connections.push_back(std::make_unique<RawConnection>(port));
      EXPECT_TRUE(connections.back()->connected()) << "connection " << i;
      if (!request.empty()) {
        EXPECT_TRUE(connections.back()->send(request));
      }
    }
    return connections;
  }

  // Another client is answered: /livez, then a session with a batch. Reports how long it took.
  static void expect_others_served(const LiveServer& server, const std::string& what) {
    const auto start = Clock::now();
    RawConnection probe(server.port());
    ASSERT_TRUE(probe.send(kLivez));
    probe.read_until(kLivezEnd, std::chrono::seconds(5));
    EXPECT_EQ(probe.status(), 200) << what << ": /livez";
    const double livez_ms = std::chrono::duration<double, std::milli>(Clock::now() - start).count();

    httplib::Client client = server.client();
    const httplib::Result created = client.Post("/v1/sessions", "{}", "application/json");
    ASSERT_TRUE(created) << what;
    ASSERT_EQ(created->status, 201) << what;
    const std::string id = nlohmann::json::parse(created->body)["id"];
    const core::SimulatedWalk walk = core::simulate_walk(core::corridor_scenario());
    const auto batch_start = Clock::now();
    const httplib::Result batch =
        client.Post("/v1/sessions/" + id + "/batches", api::one_second_batches(walk)[0].dump(),
                    "application/json");
    ASSERT_TRUE(batch) << what;
    EXPECT_EQ(batch->status, 200) << what << ": " << batch->body;
    const double batch_ms =
        std::chrono::duration<double, std::milli>(Clock::now() - batch_start).count();
    std::printf("%s: /livez answered in %.1f ms, a batch in %.1f ms\n", what.c_str(), livez_ms,
                batch_ms);
  }

  // n open event streams of a new session, each answered 200 and held open by the server; empty
  // on a failure (reported).
  static std::vector<std::unique_ptr<RawConnection>> open_event_streams(const LiveServer& server,
                                                                        std::size_t n) {
    httplib::Client client = server.client();
    const httplib::Result created = client.Post("/v1/sessions", "{}", "application/json");
    if (!created || created->status != 201) {
      ADD_FAILURE() << "cannot create a session";
      return {};
    }
    const std::string id = nlohmann::json::parse(created->body)["id"];
    const std::string request = "GET /v1/sessions/" + id + "/events HTTP/1.1\r\nHost: t\r\n\r\n";
    auto streams = open(server.port(), n, request);
    for (auto& stream : streams) {
      stream->read_until("\r\n\r\n", std::chrono::seconds(10));
      // Hundreds opened at once may find the workers still starting on a loaded machine: after the
      // queue's 1 s wait, 503 with Retry-After. A client opens it again, and so does this.
      const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
      while (stream->status() == 503 && std::chrono::steady_clock::now() < deadline) {
        stream = std::make_unique<RawConnection>(server.port());
        EXPECT_TRUE(stream->send(request));
        stream->read_until("\r\n\r\n", std::chrono::seconds(10));
      }
      if (stream->status() != 200) {
        ADD_FAILURE() << "an event stream was answered " << stream->status();
        return {};
      }
    }
    return streams;
  }

  // The defaults, with the given changes.
  static ServeConfig config(const std::function<void(ServeConfig&)>& change) {
    ServeConfig config;
    change(config);
    return config;
  }

  fs::path dir_;
};

// 16 workers and 1,000 idle keep-alive connections: with a thread per connection the 17th client
// would wait for an idle one to time out.
TEST_F(ConnectionTest, IdleKeepAliveConnectionsHoldNoWorker) {
  LiveServer server(dir_ / "db.sqlite", config([](ServeConfig& c) { c.threads = 16; }));
  auto idle = open(server.port(), 1000, kLivez);
  for (auto& connection : idle) {
    connection->read_until(kLivezEnd, std::chrono::seconds(5));
    ASSERT_EQ(connection->status(), 200);
  }
  expect_others_served(server, "1,000 idle keep-alive connections");
  ASSERT_TRUE(server.connection_counts());
  EXPECT_GE(server.connection_counts()->open, 1000u);
  EXPECT_LE(server.connection_counts()->workers, 16u);
  for (auto& connection : idle) {  // still open, and still served
    connection->forget();
    ASSERT_TRUE(connection->send(kLivez));
  }
  for (auto& connection : idle) {
    connection->read_until(kLivezEnd, std::chrono::seconds(5));
    ASSERT_EQ(connection->status(), 200);
  }
}

// 600 connections that have sent half a request line hold no worker either; once the header
// timeout passes each gets 408 and is closed, also one that keeps trickling bytes.
TEST_F(ConnectionTest, SlowHeadersHoldNoWorkerAndAreClosedAfterTheHeaderTimeout) {
  LiveServer server(dir_ / "db.sqlite", config([](ServeConfig& c) {
                      c.threads = 16;
                      c.header_timeout_s = 1;
                    }));
  auto slow = open(server.port(), 600, "GET /livez HTTP/1.1\r\nHo");
  expect_others_served(server, "600 slowloris connections");

  RawConnection trickle(server.port());
  const std::string request(kLivez);
  const auto start = Clock::now();
  std::size_t sent = 0;
  while (sent + 1 < request.size() && !trickle.closed()) {
    ASSERT_TRUE(trickle.send(request.substr(sent++, 1)));
    trickle.read_until("\r\n\r\n", std::chrono::milliseconds(150));
    if (trickle.status() != 0) break;
  }
  const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
  EXPECT_EQ(trickle.status(), 408) << "after " << sent << " bytes in " << seconds << " s";
  EXPECT_LT(sent + 1, request.size()) << "the whole request got through";
  EXPECT_GE(seconds, 0.9);

  for (auto& connection : slow) {
    connection->read_until("\r\n\r\n", std::chrono::seconds(5));
    ASSERT_EQ(connection->status(), 408);
    connection->read_until("never", std::chrono::seconds(3));
    ASSERT_TRUE(connection->closed());
  }
}

// Each open event stream holds a worker for as long as it lasts; 600 of them leave the rest
// served when there are workers for them.
TEST_F(ConnectionTest, SixHundredEventStreamsLeaveOtherClientsServed) {
  LiveServer server(dir_ / "db.sqlite", config([](ServeConfig& c) {
                      c.threads = 1300;
                      c.max_event_streams = 600;
                    }));
  const auto streams = open_event_streams(server, 600);
  ASSERT_EQ(streams.size(), 600u);
  EXPECT_GE(server.connection_counts()->busy, 600u);
  expect_others_served(server, "600 event streams");
}

// With every worker held (here by bodies that never finish arriving), a new request waits for
// one, then, after the queue timeout (1 s), is answered 503 with Retry-After and its connection
// closed.
TEST_F(ConnectionTest, AFullServerAnswers503WithRetryAfter) {
  LiveServer server(dir_ / "db.sqlite", config([](ServeConfig& c) { c.threads = 2; }));
  const auto slow_bodies =
      open(server.port(), 2,
           "POST /v1/sessions HTTP/1.1\r\nHost: t\r\nContent-Type: application/json\r\n"
           "Content-Length: 100\r\n\r\n{");
  for (int i = 0; i < 1000 && server.connection_counts()->busy < 2; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_EQ(server.connection_counts()->busy, 2u);
  RawConnection refused(server.port());
  ASSERT_TRUE(refused.send(kLivez));
  const std::string answer = refused.read_until("never", std::chrono::seconds(5));
  EXPECT_EQ(refused.status(), 503) << answer;
  EXPECT_NE(answer.find("Retry-After: 1\r\n"), std::string::npos) << answer;
  EXPECT_NE(answer.find("application/problem+json"), std::string::npos) << answer;
  EXPECT_TRUE(refused.closed());
  EXPECT_EQ(server.connection_counts()->refused, 1u);
}

constexpr std::string_view kProblemEnd = "\"about:blank\"}";  // the last bytes of a problem

// Event streams hold at most half the workers (--max-event-streams, 256 by default, is capped at
// --threads / 2): beyond that a stream is refused 503 with Retry-After, and /livez and a batch are
// answered at once rather than after the queue's 1 s wait for a worker (issue 29: 1,024 streams
// made every request 503, /livez included).
TEST_F(ConnectionTest, EventStreamsNeverHoldTheWorkersOtherRequestsNeed) {
  LiveServer server(dir_ / "db.sqlite", config([](ServeConfig& c) { c.threads = 8; }));
  const auto streams = open_event_streams(server, 4);
  ASSERT_EQ(streams.size(), 4u);
  httplib::Client client = server.client();
  const httplib::Result created = client.Post("/v1/sessions", "{}", "application/json");
  ASSERT_TRUE(created);
  const std::string id = nlohmann::json::parse(created->body)["id"];
  for (int i = 0; i < 3; ++i) {
    RawConnection refused(server.port());
    ASSERT_TRUE(refused.send("GET /v1/sessions/" + id + "/events HTTP/1.1\r\nHost: t\r\n\r\n"));
    const std::string answer = refused.read_until(kProblemEnd, std::chrono::seconds(5));
    EXPECT_EQ(refused.status(), 503) << answer;
    EXPECT_NE(answer.find("Retry-After: 5\r\n"), std::string::npos) << answer;
    EXPECT_NE(answer.find("4 event streams are open on this server"), std::string::npos) << answer;
  }
  const auto start = Clock::now();
  RawConnection probe(server.port());
  ASSERT_TRUE(probe.send(kLivez));
  probe.read_until(kLivezEnd, std::chrono::seconds(5));
  EXPECT_EQ(probe.status(), 200);
  // Waiting for a worker would take the queue timeout (1 s), then answer 503.
  EXPECT_LT(std::chrono::duration<double>(Clock::now() - start).count(), 0.9)
      << "/livez waited for a worker";
  expect_others_served(server, "event streams at their bound");
}

// One read ticket opens at most --max-event-streams-per-ticket streams, one API key at most
// --max-event-streams-per-key (its tickets included); beyond either, 429 with Retry-After. Another
// key's streams are not counted against it.
TEST_F(ConnectionTest, EventStreamsAreBoundedPerTicketAndPerKey) {
  const std::string alice = "alice-key-0123456789abcdef";
  const std::string bob = "bob-key-fedcba9876543210";
  LiveServer server(dir_ / "db.sqlite", config([](ServeConfig& c) {
                      c.max_event_streams_per_key = 3;
                      c.max_event_streams_per_ticket = 2;
                    }),
                    api::ApiKeys::parse("alice:" + alice + "\nbob:" + bob + "\n"));
  httplib::Client client = server.client();
  const auto session_of = [&client](const std::string& key) {
    const httplib::Result created =
        client.Post("/v1/sessions", {{"Authorization", "Bearer " + key}}, "{}", "application/json");
    EXPECT_TRUE(created && created->status == 201);
    return created ? nlohmann::json::parse(created->body)["id"].get<std::string>() : "";
  };
  const std::string id = session_of(alice);
  const auto ticket = [&] {
    const httplib::Result issued = client.Post("/v1/sessions/" + id + "/events/ticket",
                                               {{"Authorization", "Bearer " + alice}}, "", "");
    EXPECT_TRUE(issued && issued->status == 200);
    return issued ? nlohmann::json::parse(issued->body)["ticket"].get<std::string>() : "";
  };
  std::vector<std::unique_ptr<RawConnection>> held;
  // The status a new stream is answered with; one answered 200 is kept open.
  const auto stream = [&](const std::string& session, const std::string& query,
                          const std::string& header) {
    auto connection = std::make_unique<RawConnection>(server.port());
    EXPECT_TRUE(connection->send("GET /v1/sessions/" + session + "/events" + query +
                                 " HTTP/1.1\r\nHost: t\r\n" + header + "\r\n"));
    const std::string answer = connection->read_until("\r\n\r\n", std::chrono::seconds(5));
    const int status = connection->status();
    if (status == 429) {
      EXPECT_NE(answer.find("Retry-After: 5\r\n"), std::string::npos) << answer;
    }
    if (status == 200) held.push_back(std::move(connection));
    return status;
  };
  const std::string first = ticket();
  EXPECT_EQ(stream(id, "?ticket=" + first, ""), 200);
  EXPECT_EQ(stream(id, "?ticket=" + first, ""), 200);
  EXPECT_EQ(stream(id, "?ticket=" + first, ""), 429) << "a third stream on one ticket";
  EXPECT_EQ(stream(id, "?ticket=" + ticket(), ""), 200) << "another ticket of the same key";
  EXPECT_EQ(stream(id, "", "Authorization: Bearer " + alice + "\r\n"), 429)
      << "a fourth stream of the key";
  EXPECT_EQ(stream(id, "?ticket=" + ticket(), ""), 429) << "a fourth stream of the key";
  EXPECT_EQ(stream(session_of(bob), "", "Authorization: Bearer " + bob + "\r\n"), 200)
      << "another key";

  // A stream whose client has gone gives its place back within about a second.
  held.front().reset();
  const auto closed_at = Clock::now();
  int status = 0;
  while ((status = stream(id, "?ticket=" + first, "")) == 429 &&
         Clock::now() - closed_at < std::chrono::seconds(5)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  EXPECT_EQ(status, 200);
  std::printf("a closed stream's place was free again after %.2f s\n",
              std::chrono::duration<double>(Clock::now() - closed_at).count());
}

TEST_F(ConnectionTest, ConnectionsBeyondTheLimitAre503AndIdleOnesCloseAfterTheKeepAliveTimeout) {
  LiveServer server(dir_ / "db.sqlite", config([](ServeConfig& c) {
                      c.max_connections = 10;
                      c.keep_alive_timeout_s = 1;
                    }));
  auto held = open(server.port(), 10, "");
  // The accept loop adopts connections in order: wait until all ten are held.
  for (int i = 0; i < 200 && server.connection_counts()->open < 10; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  RawConnection eleventh(server.port());
  eleventh.read_until("never", std::chrono::seconds(5));
  EXPECT_EQ(eleventh.status(), 503);
  EXPECT_TRUE(eleventh.closed());

  const auto start = Clock::now();
  for (auto& connection : held) {
    connection->read_until("never", std::chrono::seconds(5));
    EXPECT_TRUE(connection->closed());
  }
  const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
  EXPECT_LT(seconds, 4.0) << "idle connections were not closed after the keep-alive timeout";

  // The refusal, which never reached the router, is counted for the operator.
  httplib::Client client = server.client();
  const httplib::Result metrics = client.Get("/metrics");
  ASSERT_TRUE(metrics);
  EXPECT_NE(metrics->body.find("pedonav_connections_refused_total 1\n"), std::string::npos)
      << metrics->body;
  EXPECT_NE(metrics->body.find("# TYPE pedonav_connections_open gauge\n"), std::string::npos);
}

}  // namespace
}  // namespace pedonav::server
