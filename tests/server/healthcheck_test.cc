// `pedonav healthcheck` against the real server: 0 when /readyz answers 2xx, 1 when nothing
// answers in time or the answer is not 2xx, 2 for a URL it cannot use.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <sstream>

#include "server/healthcheck_command.h"
#include "tests/server/live_server.h"

namespace pedonav::server {
namespace {

namespace fs = std::filesystem;

EnvLookup env_of(std::map<std::string, std::string> values) {
  return [values = std::move(values)](const std::string& name) -> std::optional<std::string> {
    const auto it = values.find(name);
    return it == values.end() ? std::nullopt : std::optional<std::string>(it->second);
  };
}

struct Outcome {
  int exit_code = -1;
  std::string out;
  std::string err;
};

Outcome check(const std::string& url, const EnvLookup& env = env_of({}), int timeout_s = 3) {
  std::ostringstream out;
  std::ostringstream err;
  const int code = run_healthcheck({.url = url, .timeout_s = timeout_s}, env, out, err);
  return {code, out.str(), err.str()};
}

class HealthcheckTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("pedonav_health_" +
            std::string(testing::UnitTest::GetInstance()->current_test_info()->name()) + "_" +
            std::to_string(getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

TEST_F(HealthcheckTest, ReadyServerExitsZero) {
  LiveServer server(dir_ / "db.sqlite");
  const Outcome outcome = check("http://127.0.0.1:" + std::to_string(server.port()) + "/readyz");
  EXPECT_EQ(outcome.exit_code, 0) << outcome.err;
  EXPECT_NE(outcome.out.find("200"), std::string::npos) << outcome.out;
  EXPECT_NE(outcome.out.find("ready"), std::string::npos) << outcome.out;
}

TEST_F(HealthcheckTest, AnswerOtherThan2xxExitsOne) {
  LiveServer server(dir_ / "db.sqlite");
  const Outcome outcome =
      check("http://127.0.0.1:" + std::to_string(server.port()) + "/v1/sessions/none");
  EXPECT_EQ(outcome.exit_code, 1);
  EXPECT_NE(outcome.err.find("404"), std::string::npos) << outcome.err;
}

TEST_F(HealthcheckTest, StoppedServerExitsOne) {
  int port = 0;
  {
    LiveServer server(dir_ / "db.sqlite");
    port = server.port();
  }
  const Outcome outcome = check("http://127.0.0.1:" + std::to_string(port) + "/readyz");
  EXPECT_EQ(outcome.exit_code, 1);
  EXPECT_NE(outcome.err.find("no answer"), std::string::npos) << outcome.err;
}

TEST_F(HealthcheckTest, ServerThatNeverAnswersExitsOneAfterTheTimeout) {
  // The kernel completes the handshake on a listening socket nobody accepts from.
  const int listener = socket(AF_INET, SOCK_STREAM, 0);
  ASSERT_GE(listener, 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t length = sizeof(address);
  ASSERT_EQ(bind(listener, reinterpret_cast<sockaddr*>(&address), length), 0);
  ASSERT_EQ(listen(listener, 4), 0);
  ASSERT_EQ(getsockname(listener, reinterpret_cast<sockaddr*>(&address), &length), 0);
  const auto start = std::chrono::steady_clock::now();
  const Outcome outcome = check(
      "http://127.0.0.1:" + std::to_string(ntohs(address.sin_port)) + "/readyz", env_of({}), 1);
  const double elapsed_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  close(listener);
  EXPECT_EQ(outcome.exit_code, 1);
  EXPECT_GE(elapsed_s, 0.9);
  EXPECT_LT(elapsed_s, 5.0);
}

TEST_F(HealthcheckTest, UnusableUrlExitsTwo) {
  for (const std::string url :
       {"127.0.0.1:8080/readyz", "ftp://127.0.0.1/readyz", "http:///readyz"}) {
    const Outcome outcome = check(url);
    EXPECT_EQ(outcome.exit_code, 2) << url;
    EXPECT_NE(outcome.err.find(url), std::string::npos) << outcome.err;
  }
}

TEST(HealthcheckUrlTest, DefaultFollowsTheServersEnvironment) {
  EXPECT_EQ(default_health_url(env_of({})), "http://127.0.0.1:8080/readyz");
  EXPECT_EQ(default_health_url(env_of({{"PEDONAV_HOST", "0.0.0.0"}, {"PEDONAV_PORT", "9000"}})),
            "http://127.0.0.1:9000/readyz");
  EXPECT_EQ(default_health_url(env_of({{"PEDONAV_HOST", "::"}})), "http://127.0.0.1:8080/readyz");
  EXPECT_EQ(default_health_url(env_of({{"PEDONAV_HOST", "10.1.2.3"}})),
            "http://10.1.2.3:8080/readyz");
  EXPECT_EQ(default_health_url(env_of({{"PEDONAV_HOST", "::1"}})), "http://[::1]:8080/readyz");
  EXPECT_EQ(default_health_url(env_of({{"PEDONAV_TLS_CERT", "/etc/pedonav/cert.pem"}})),
            "https://127.0.0.1:8080/readyz");
}

// The subcommand as the container's HEALTHCHECK runs it: no flags, the port from the environment.
TEST_F(HealthcheckTest, BinaryReadsThePortFromTheEnvironment) {
  LiveServer server(dir_ / "db.sqlite");
  const std::string binary = PEDONAV_BINARY;
  const auto run = [&](const std::string& port) {
    const int status = std::system(
        ("PEDONAV_PORT=" + port + " " + binary + " healthcheck >/dev/null 2>&1").c_str());
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  };
  EXPECT_EQ(run(std::to_string(server.port())), 0);
  server.stop();
  EXPECT_EQ(run(std::to_string(server.port())), 1);
}

}  // namespace
}  // namespace pedonav::server
