// `pedonav serve` as a process: killed with SIGKILL it loses no acknowledged batch, stopped with
// SIGTERM it exits cleanly, and it refuses to listen beyond loopback without API keys.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <regex>
#include <sstream>
#include <thread>

#include "core/simulator.h"
#include "tests/api/service_fixture.h"
#include "tests/server/http_client.h"
#include "tests/server/self_signed_cert.h"

extern char** environ;

namespace pedonav::server {
namespace {

namespace fs = std::filesystem;

// A `pedonav serve` child process on a free port, its stderr in a file.
class ServeProcess {
 public:
  ServeProcess(const fs::path& dir, const std::vector<std::string>& extra = {})
      : log_(dir / ("serve_" + std::to_string(counter_++) + ".log")) {
    std::vector<std::string> args = {
        PEDONAV_BINARY,   "serve", "--port", "0", "--db", (dir / "db.sqlite").string(),
        "--no-access-log"};
    args.insert(args.end(), extra.begin(), extra.end());
    std::vector<char*> argv;
    for (std::string& arg : args) argv.push_back(arg.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, 2, log_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn(&pid_, argv[0], &actions, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&actions);
    // The server prints its address once it listens.
    const std::regex listening("listening on https?://127\\.0\\.0\\.1:(\\d+)");
    for (int i = 0; i < 500 && port_ < 0 && !exited(); ++i) {
      std::smatch match;
      const std::string text = log();
      if (std::regex_search(text, match, listening)) port_ = std::stoi(match[1]);
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }
  ~ServeProcess() {
    if (!exited()) kill(SIGKILL);
  }

  int port() const { return port_; }
  std::string log() const {
    std::ifstream file(log_);
    std::stringstream text;
    text << file.rdbuf();
    return text.str();
  }
  bool exited() {
    if (status_ >= 0) return true;
    int status = 0;
    if (waitpid(pid_, &status, WNOHANG) == pid_) status_ = status;
    return status_ >= 0;
  }
  // Waits for the process to exit by itself; returns its exit code (-signal when killed).
  int wait() {
    int status = status_;
    if (status < 0) waitpid(pid_, &status, 0);
    status_ = status;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -WTERMSIG(status);
  }
  // Sends a signal and waits for the process; returns its exit code (-signal when killed).
  int kill(int signal) {
    ::kill(pid_, signal);
    int status = 0;
    waitpid(pid_, &status, 0);
    status_ = status;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -WTERMSIG(status);
  }

 private:
  static inline int counter_ = 0;
  fs::path log_;
  pid_t pid_ = -1;
  int port_ = -1;
  int status_ = -1;
};

class ProcessTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           (std::string("pedonav_process_") +
            ::testing::UnitTest::GetInstance()->current_test_info()->name() + "_" +
            std::to_string(getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

nlohmann::json request(int port, const std::string& method, const std::string& path,
                       const nlohmann::json& body = nullptr) {
  httplib::Client client("127.0.0.1", port);
  const httplib::Result result =
      method == "GET" ? client.Get(path) : client.Post(path, body.dump(), "application/json");
  EXPECT_TRUE(result) << method << " " << path;
  if (!result) return nullptr;
  EXPECT_LT(result->status, 300) << result->body;
  return nlohmann::json::parse(result->body);
}

TEST_F(ProcessTest, KilledServerKeepsEveryAcknowledgedBatch) {
  const core::SimulatedWalk walk = core::simulate_walk(core::corridor_scenario());
  const std::vector<nlohmann::json> batches = api::one_second_batches(walk);
  const std::size_t half = batches.size() / 2;
  std::string interrupted;
  std::string uninterrupted;
  std::size_t acknowledged_steps = 0;
  {
    ServeProcess server(dir_);
    ASSERT_GT(server.port(), 0) << server.log();
    interrupted = request(server.port(), "POST", "/v1/sessions", nlohmann::json::object())["id"];
    uninterrupted = request(server.port(), "POST", "/v1/sessions", nlohmann::json::object())["id"];
    for (std::size_t i = 0; i < half; ++i) {
      acknowledged_steps = request(server.port(), "POST",
                                   "/v1/sessions/" + interrupted + "/batches", batches[i])["steps"];
    }
    EXPECT_EQ(server.kill(SIGKILL), -SIGKILL);
  }
  ServeProcess server(dir_);
  ASSERT_GT(server.port(), 0) << server.log();
  EXPECT_EQ(request(server.port(), "GET", "/v1/sessions/" + interrupted)["batches"], half);
  // The latest steps, written a few at a time, had no rows yet: reading them replays the session.
  EXPECT_EQ(
      request(server.port(), "GET", "/v1/sessions/" + interrupted + "/steps?limit=10000")["steps"]
          .size(),
      acknowledged_steps);
  for (std::size_t i = half; i < batches.size(); ++i) {
    request(server.port(), "POST", "/v1/sessions/" + interrupted + "/batches", batches[i]);
  }
  for (const nlohmann::json& batch : batches) {
    request(server.port(), "POST", "/v1/sessions/" + uninterrupted + "/batches", batch);
  }
  const nlohmann::json a =
      request(server.port(), "GET", "/v1/sessions/" + interrupted + "/steps?limit=10000");
  const nlohmann::json b =
      request(server.port(), "GET", "/v1/sessions/" + uninterrupted + "/steps?limit=10000");
  EXPECT_GT(a["steps"].size(), 80u);
  EXPECT_EQ(a["steps"].dump(), b["steps"].dump());
}

TEST_F(ProcessTest, SigtermStopsCleanly) {
  ServeProcess server(dir_);
  ASSERT_GT(server.port(), 0) << server.log();
  request(server.port(), "POST", "/v1/sessions", nlohmann::json::object());
  EXPECT_EQ(server.kill(SIGTERM), 0) << server.log();
  EXPECT_NE(server.log().find("stopped"), std::string::npos);
}

TEST_F(ProcessTest, RefusesARemoteAddressWithoutKeys) {
  ServeProcess server(dir_, {"--host", "0.0.0.0"});
  EXPECT_EQ(server.port(), -1);
  for (int i = 0; i < 200 && !server.exited(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_TRUE(server.exited());
  EXPECT_NE(server.log().find("without API keys"), std::string::npos) << server.log();
}

TEST_F(ProcessTest, ServesHttpsWithTheGivenCertificate) {
  write_self_signed_cert(dir_ / "cert.pem", dir_ / "key.pem");
  ServeProcess server(
      dir_, {"--tls-cert", (dir_ / "cert.pem").string(), "--tls-key", (dir_ / "key.pem").string()});
  ASSERT_GT(server.port(), 0) << server.log();
  EXPECT_NE(server.log().find("listening on https://"), std::string::npos) << server.log();

  httplib::SSLClient client("127.0.0.1", server.port());
  client.set_ca_cert_path((dir_ / "cert.pem").c_str());
  client.enable_server_certificate_verification(true);
  const httplib::Result created = client.Post("/v1/sessions", "{}", "application/json");
  ASSERT_TRUE(created) << httplib::to_string(created.error()) << "\n" << server.log();
  EXPECT_EQ(created->status, 201) << created->body;
  const std::string id = nlohmann::json::parse(created->body)["id"];
  const httplib::Result session = client.Get("/v1/sessions/" + id);
  ASSERT_TRUE(session);
  EXPECT_EQ(nlohmann::json::parse(session->body)["status"], "active");

  // A client that does not trust the certificate refuses it; plain HTTP gets no answer.
  httplib::SSLClient untrusting("127.0.0.1", server.port());
  untrusting.enable_server_certificate_verification(true);
  const httplib::Result refused = untrusting.Get("/livez");
  ASSERT_FALSE(refused);
  EXPECT_EQ(refused.error(), httplib::Error::SSLServerVerification);
  httplib::Client plain("127.0.0.1", server.port());
  plain.set_read_timeout(5);
  EXPECT_FALSE(plain.Get("/livez"));
  EXPECT_EQ(server.kill(SIGTERM), 0) << server.log();
}

TEST_F(ProcessTest, NamesAMissingOrMismatchedCertificateAndExits) {
  write_self_signed_cert(dir_ / "cert.pem", dir_ / "key.pem");
  write_self_signed_cert(dir_ / "other_cert.pem", dir_ / "other_key.pem");
  const std::string missing = (dir_ / "missing.pem").string();
  ServeProcess no_cert(dir_, {"--tls-cert", missing, "--tls-key", (dir_ / "key.pem").string()});
  EXPECT_EQ(no_cert.wait(), 2);
  EXPECT_NE(no_cert.log().find("cannot read --tls-cert " + missing + ": No such file"),
            std::string::npos)
      << no_cert.log();

  ServeProcess mismatched(dir_, {"--tls-cert", (dir_ / "cert.pem").string(), "--tls-key",
                                 (dir_ / "other_key.pem").string()});
  EXPECT_EQ(mismatched.wait(), 1);
  EXPECT_NE(mismatched.log().find("cannot use --tls-cert"), std::string::npos) << mismatched.log();
  EXPECT_EQ(mismatched.port(), -1);
}

}  // namespace
}  // namespace pedonav::server
