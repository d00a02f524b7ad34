// The adversarial corpus (tests/server/adversarial_cases.h) against a real `pedonav serve` with
// two API keys, over raw sockets: every malformed request gets a 4xx problem+json answer (never a
// 5xx, a hang or an empty error), the process survives, and the stored sessions stay byte for
// byte what they were. Every failing case is reported by class and name in one run.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <regex>
#include <sstream>
#include <thread>

#include "core/simulator.h"
#include "tests/api/service_fixture.h"
#include "tests/server/adversarial_cases.h"
#include "tests/server/raw_http.h"

extern char** environ;

namespace pedonav::testing {
namespace {

namespace fs = std::filesystem;

const std::string kAliceKey = "alice-key-0123456789abcdef";
const std::string kBobKey = "bob-key-fedcba9876543210";

// `pedonav serve --port 0 --db DIR/x.db` with keys for alice and bob, its stderr in DIR.
class ServeProcess {
 public:
  explicit ServeProcess(fs::path dir) : dir_(std::move(dir)) { start(); }
  ~ServeProcess() { kill_now(); }

  void start() {
    log_ = dir_ / ("serve_" + std::to_string(starts_++) + ".log");
    std::vector<std::string> args = {PEDONAV_BINARY,   "serve",
                                     "--port",         "0",
                                     "--db",           (dir_ / "x.db").string(),
                                     "--read-timeout", "2",
                                     "--api-keys",     "alice:" + kAliceKey + ",bob:" + kBobKey};
    std::vector<char*> argv;
    for (std::string& arg : args) argv.push_back(arg.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, 2, log_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn(&pid_, argv[0], &actions, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&actions);
    status_ = -1;
    port_ = -1;
    const std::regex listening("listening on http://127\\.0\\.0\\.1:(\\d+)");
    for (int i = 0; i < 1000 && port_ < 0 && !exited(); ++i) {
      std::smatch match;
      const std::string text = log();
      if (std::regex_search(text, match, listening)) port_ = std::stoi(match[1]);
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    for (int i = 0; i < 500 && port_ > 0; ++i) {
      const RawResponse ready = raw_exchange(port_, http("GET", "/readyz"));
      if (ready.outcome == RawResponse::Outcome::kResponse && ready.status == 200) return;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }
  void restart() {
    kill_now();
    start();
  }
  void kill_now() {
    if (exited()) return;
    ::kill(pid_, SIGKILL);
    int status = 0;
    waitpid(pid_, &status, 0);
    status_ = status;
  }
  bool exited() {
    if (status_ >= 0) return true;
    int status = 0;
    if (waitpid(pid_, &status, WNOHANG) == pid_) status_ = status;
    return status_ >= 0;
  }
  std::string how_it_ended() const {
    if (WIFSIGNALED(status_)) return "killed by signal " + std::to_string(WTERMSIG(status_));
    return "exited with " + std::to_string(WEXITSTATUS(status_));
  }
  int port() const { return port_; }
  pid_t pid() const { return pid_; }
  std::string log() const {
    std::ifstream file(log_);
    std::stringstream text;
    text << file.rdbuf();
    return text.str();
  }

 private:
  fs::path dir_;
  fs::path log_;
  int starts_ = 0;
  pid_t pid_ = -1;
  int port_ = -1;
  int status_ = -1;
};

RawResponse send_json(int port, const std::string& method, const std::string& target,
                      const std::string& body, const std::string& key) {
  return raw_exchange(port, json_request(method, target, body, key), {std::chrono::seconds(30)});
}

// Creates the sessions the corpus refers to: alice's and bob's with real batches of the simulated
// corridor walk, alice's empty one, and one empty session per seq case.
void create_sessions(int port, const CorpusContext& context) {
  const core::SimulatedWalk walk = core::simulate_walk(core::corridor_scenario());
  const std::vector<nlohmann::json> batches = api::one_second_batches(walk);
  for (const auto& [key, id, count] :
       std::vector<std::tuple<std::string, std::string, std::int64_t>>{
           {kAliceKey, context.alice_session, context.alice_next_seq},
           {kBobKey, context.bob_session, 15},
           {kAliceKey, context.empty_session, 0}}) {
    ASSERT_EQ(send_json(port, "PUT", "/v1/sessions/" + id, R"({"name":"adversarial"})", key).status,
              201);
    for (std::int64_t seq = 0; seq < count; ++seq) {
      const RawResponse ack = send_json(port, "POST", "/v1/sessions/" + id + "/batches",
                                        batches[static_cast<std::size_t>(seq)].dump(), key);
      ASSERT_EQ(ack.status, 200) << ack.body;
    }
  }
  for (const std::string& id : context.seq_sessions) {
    ASSERT_EQ(send_json(port, "PUT", "/v1/sessions/" + id, "{}", kAliceKey).status, 201);
  }
}

// What the API serves about the stored sessions, request by request ("status body").
using Snapshot = std::map<std::string, std::string>;

Snapshot snapshot(int port, const CorpusContext& context, bool with_seq_sessions) {
  Snapshot state;
  const auto read = [&](const std::string& key, const std::string& target) {
    const RawResponse response = raw_exchange(port, http("GET", target, auth(key)));
    state[key.substr(0, 3) + " " + target] =
        response.outcome == RawResponse::Outcome::kResponse
            ? std::to_string(response.status) + " " + response.body
            : "no response";
  };
  for (const auto& [key, id] :
       std::vector<std::pair<std::string, std::string>>{{kAliceKey, context.alice_session},
                                                        {kBobKey, context.bob_session},
                                                        {kAliceKey, context.empty_session}}) {
    for (const std::string suffix : {"", "/trajectory", "/steps", "/summary", "/track"}) {
      read(key, "/v1/sessions/" + id + suffix);
    }
  }
  for (const std::string& key : {kAliceKey, kBobKey}) {
    read(key, "/v1/sessions?limit=500");
    read(key, "/v1/devices/" + context.device);
  }
  if (with_seq_sessions) {
    for (const std::string& id : context.seq_sessions) read(kAliceKey, "/v1/sessions/" + id);
  }
  return state;
}

std::string differences(const Snapshot& before, const Snapshot& after) {
  std::string text;
  for (const auto& [name, value] : before) {
    const auto found = after.find(name);
    if (found == after.end() || found->second != value) {
      text += "\n  " + name + ": was " + value.substr(0, 120) + "\n    now " +
              (found == after.end() ? "missing" : found->second.substr(0, 120));
    }
  }
  return text;
}

std::string printable(const std::string& bytes, std::size_t max) {
  std::string out;
  for (const char c : bytes.substr(0, max)) {
    const auto u = static_cast<unsigned char>(c);
    if (u >= 0x20 && u < 0x7f) {
      out += c;
    } else {
      char hex[8];
      std::snprintf(hex, sizeof hex, "\\x%02x", u);
      out += hex;
    }
  }
  return bytes.size() > max ? out + "..." : out;
}

std::string describe(const RawResponse& response) {
  switch (response.outcome) {
    case RawResponse::Outcome::kTimeout:
      return "no response within the timeout (hang)";
    case RawResponse::Outcome::kClosedWithoutResponse:
      return "connection closed without a response";
    case RawResponse::Outcome::kConnectFailed:
      return "could not connect";
    case RawResponse::Outcome::kUnparsable:
      return "unparsable response: " + printable(response.body, 80);
    case RawResponse::Outcome::kResponse:
      break;
  }
  return "status " + std::to_string(response.status) + ", content-type '" +
         response.header("content-type").value_or("") + "', body '" +
         printable(response.body, 100) + "'";
}

std::string replace_all(std::string text, const std::string& from, const std::string& to) {
  for (std::size_t at = text.find(from); at != std::string::npos; at = text.find(from, at)) {
    text.replace(at, from.size(), to);
    at += to.size();
  }
  return text;
}

// What is wrong with the answer to one case ("" when nothing).
std::string check(const AdversarialCase& c, const RawResponse& response, const RawResponse* twin) {
  if (response.outcome != RawResponse::Outcome::kResponse) return describe(response);
  std::vector<std::string> problems;
  const bool status_ok = c.statuses.empty() ? response.status >= 400 && response.status <= 499
                                            : std::find(c.statuses.begin(), c.statuses.end(),
                                                        response.status) != c.statuses.end();
  if (!status_ok) {
    std::string wanted;
    for (const int s : c.statuses) wanted += (wanted.empty() ? "" : "/") + std::to_string(s);
    problems.push_back("expected " + (wanted.empty() ? std::string("4xx") : wanted));
  }
  const std::string type = response.header("content-type").value_or("");
  const bool served = c.tolerated && response.status < 300;
  if (served) {
    // Taken as well-formed: only the status and the stored state are checked.
  } else if (type.substr(0, type.find(';')) != "application/problem+json") {
    problems.push_back("not application/problem+json");
  } else {
    const nlohmann::json body = nlohmann::json::parse(response.body, nullptr, false);
    if (!body.is_object() || !body.contains("status") || body["status"] != response.status) {
      problems.push_back("problem body without the matching status");
    }
  }
  if (c.expect_close && !response.closed_after) problems.push_back("connection left open");
  if (!response.extra.empty()) {
    problems.push_back("more bytes after the response: " + printable(response.extra, 60));
  }
  if (twin != nullptr) {
    if (twin->outcome != RawResponse::Outcome::kResponse) {
      problems.push_back("the unused-id twin got " + describe(*twin));
    } else if (twin->status != response.status ||
               replace_all(response.body, c.id, c.twin_id) != twin->body) {
      problems.push_back("differs from an unused id's answer (" + describe(*twin) + ")");
    }
  }
  if (problems.empty()) return "";
  std::string text;
  for (const std::string& p : problems) text += (text.empty() ? "" : "; ") + p;
  return text + "; got " + describe(response);
}

class AdversarialTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           (std::string("pedonav_adversarial_") +
            ::testing::UnitTest::GetInstance()->current_test_info()->name() + "_" +
            std::to_string(getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    context_.alice_key = kAliceKey;
    context_.bob_key = kBobKey;
    context_.alice_session = "adv-alice-walk";
    context_.bob_session = "adv-bob-walk";
    context_.empty_session = "adv-alice-empty";
    context_.alice_next_seq = 20;
  }
  void TearDown() override { fs::remove_all(dir_); }

  fs::path dir_;
  CorpusContext context_;
};

TEST_F(AdversarialTest, MalformedRequestsGetProblemJsonAndChangeNothing) {
  const std::vector<AdversarialCase> corpus = adversarial_corpus(context_);
  ASSERT_GE(corpus.size(), 300u);
  ServeProcess server(dir_);
  ASSERT_GT(server.port(), 0) << server.log();
  ASSERT_NO_FATAL_FAILURE(create_sessions(server.port(), context_));
  const Snapshot before = snapshot(server.port(), context_, true);
  ASSERT_EQ(before, snapshot(server.port(), context_, true)) << "the state reads are not stable";

  std::vector<std::string> failures;
  std::map<std::string, int> per_group;
  Snapshot group_start = snapshot(server.port(), context_, false);
  const auto group_changed_state = [&](const std::string& group) {
    const Snapshot now = snapshot(server.port(), context_, false);
    const std::string changed = differences(group_start, now);
    if (!changed.empty()) {
      failures.push_back("[" + group + "] changed the stored sessions:" + changed);
      ADD_FAILURE() << failures.back();
    }
    group_start = now;
  };
  for (std::size_t i = 0; i < corpus.size(); ++i) {
    const AdversarialCase& c = corpus[i];
    const std::string label = c.group + "/" + c.name;
    SCOPED_TRACE(label);
    ++per_group[c.group];
    std::optional<RawResponse> twin;
    if (!c.twin.empty()) twin = raw_exchange(server.port(), c.twin);
    const RawResponse response =
        raw_exchange(server.port(), c.request(),
                     {.timeout = std::chrono::seconds(8),
                      .close_wait = c.expect_close ? std::chrono::milliseconds(500)
                                                   : std::chrono::milliseconds(0)});
    std::string problem = check(c, response, twin ? &*twin : nullptr);
    // A crash may take a moment to be seen after the connection drops.
    for (int wait = 0; wait < 50 && response.outcome != RawResponse::Outcome::kResponse &&
                       response.outcome != RawResponse::Outcome::kTimeout && !server.exited();
         ++wait) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    if (server.exited()) {
      problem += (problem.empty() ? "" : "; ") + std::string("the server died: ") +
                 server.how_it_ended() + "\n" + server.log().substr(0, 2000);
      server.restart();
    } else if (response.outcome == RawResponse::Outcome::kTimeout) {
      problem += "; the server was restarted to free the stuck request";
      server.restart();
    }
    if (!problem.empty()) {
      failures.push_back(label + ": " + problem);
      ADD_FAILURE() << failures.back();
    }
    if (i + 1 == corpus.size() || corpus[i + 1].group != c.group) group_changed_state(c.group);
  }

  EXPECT_FALSE(server.exited()) << server.how_it_ended();
  const RawResponse live = raw_exchange(server.port(), http("GET", "/livez"));
  EXPECT_EQ(live.status, 200) << describe(live);
  const std::string changed = differences(before, snapshot(server.port(), context_, true));
  EXPECT_TRUE(changed.empty()) << "stored sessions changed:" << changed;

  std::cout << "adversarial corpus: " << corpus.size() << " cases";
  for (const auto& [group, n] : per_group) std::cout << ", " << group << " " << n;
  std::cout << "\n" << failures.size() << " failures:\n";
  for (const std::string& failure : failures) std::cout << "  " << failure << "\n";
}

// PUT of a session id another key owns answers exactly as a PUT of an unused id: nothing tells
// alice that bob has a session of that name, and bob's session stays as it was.
TEST_F(AdversarialTest, PutOfAnotherKeysSessionIdAnswersLikeAnUnusedId) {
  ServeProcess server(dir_);
  ASSERT_GT(server.port(), 0) << server.log();
  ASSERT_EQ(send_json(server.port(), "PUT", "/v1/sessions/adv-bob-walk", "{}", kBobKey).status,
            201);
  const std::string bob_before =
      raw_exchange(server.port(), http("GET", "/v1/sessions/adv-bob-walk", auth(kBobKey))).body;
  const RawResponse unused =
      send_json(server.port(), "PUT", "/v1/sessions/adv-never-used", "{}", kAliceKey);
  const RawResponse foreign =
      send_json(server.port(), "PUT", "/v1/sessions/adv-bob-walk", "{}", kAliceKey);
  EXPECT_EQ(unused.status, 201) << describe(unused);
  EXPECT_EQ(foreign.status, unused.status) << describe(foreign);
  EXPECT_EQ(
      raw_exchange(server.port(), http("GET", "/v1/sessions/adv-bob-walk", auth(kBobKey))).body,
      bob_before);
}

// The limit is on the fields the client sent: 100 pass (cpp-httplib adds four of its own, which
// made 97 the first refused), 101 get 431 and the connection closed.
TEST_F(AdversarialTest, HeaderFieldsAreCountedAsTheClientSentThem) {
  ServeProcess server(dir_);
  ASSERT_GT(server.port(), 0) << server.log();
  const auto with_fields = [](int n) {  // Host and n - 1 more
    Headers headers;
    for (int i = 1; i < n; ++i) headers.emplace_back("X-H" + std::to_string(i), "v");
    return http("GET", "/livez", headers);
  };
  const RawResponse hundred = raw_exchange(server.port(), with_fields(100));
  EXPECT_EQ(hundred.status, 200) << describe(hundred);
  const RawResponse over =
      raw_exchange(server.port(), with_fields(101), {.close_wait = std::chrono::seconds(2)});
  EXPECT_EQ(over.status, 431) << describe(over);
  EXPECT_TRUE(over.closed_after);
}

// A chunk size cpp-httplib's strtoul would misread, or bare-LF framing, is refused as soon as its
// byte arrives: not after the read timeout (2 s here, 30 s by default), which is when a size of -5
// (2^64 - 5 bytes to strtoul) was answered. A sound chunked body, with an extension, is served,
// and the request after it on the same connection too.
TEST_F(AdversarialTest, BrokenChunkFramingIsRefusedAtOnceAndSoundFramingServed) {
  ServeProcess server(dir_);
  ASSERT_GT(server.port(), 0) << server.log();
  const std::string head =
      "POST /v1/sessions HTTP/1.1\r\nHost: 127.0.0.1\r\nAuthorization: Bearer " + kAliceKey +
      "\r\nContent-Type: application/json\r\nTransfer-Encoding: chunked\r\n\r\n";
  for (const std::string& body :
       {std::string("-5\r\n{}\r\n0\r\n\r\n"), std::string("0x2\r\n{}\r\n0\r\n\r\n"),
        std::string(" 2\r\n{}\r\n0\r\n\r\n"), std::string("2\n{}\n0\n\n")}) {
    SCOPED_TRACE(printable(body, 40));
    const auto start = std::chrono::steady_clock::now();
    const RawResponse refused =
        raw_exchange(server.port(), head + body, {.close_wait = std::chrono::seconds(2)});
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    EXPECT_EQ(refused.status, 400) << describe(refused);
    EXPECT_TRUE(refused.closed_after);
    EXPECT_LT(seconds, 1.5) << "answered only after the read timeout";
  }
  const RawResponse sound =
      raw_exchange(server.port(), head + "2;name=value\r\n{}\r\n0\r\n\r\n" + http("GET", "/livez"),
                   {.close_wait = std::chrono::milliseconds(500)});
  EXPECT_EQ(sound.status, 201) << describe(sound);
  EXPECT_TRUE(sound.extra.starts_with("HTTP/1.1 200 OK\r\n")) << printable(sound.extra, 100);
  EXPECT_FALSE(sound.closed_after);
}

// Runs a command to its end; its exit status and what it printed on stdout and stderr.
std::pair<int, std::string> run_to_end(const std::string& command) {
  FILE* pipe = ::popen((command + " 2>&1").c_str(), "r");
  std::string output;
  char buffer[4096];
  for (std::size_t n = 0; (n = std::fread(buffer, 1, sizeof buffer, pipe)) > 0;) {
    output.append(buffer, n);
  }
  const int status = ::pclose(pipe);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, output};
}

TEST_F(AdversarialTest, ASecondServerOnTheSameDatabaseOrPortIsRefused) {
  ServeProcess first(dir_);
  ASSERT_GT(first.port(), 0) << first.log();
  const auto [db_status, db_output] =
      run_to_end(std::string(PEDONAV_BINARY) + " serve --port 0 --db " + (dir_ / "x.db").string());
  EXPECT_EQ(db_status, 1);
  EXPECT_NE(db_output.find("is in use by another pedonav serve (pid " +
                           std::to_string(first.pid()) + ","),
            std::string::npos)
      << db_output;
  const auto [port_status, port_output] =
      run_to_end(std::string(PEDONAV_BINARY) + " serve --port " + std::to_string(first.port()) +
                 " --db " + (dir_ / "other.db").string());
  EXPECT_EQ(port_status, 1);
  EXPECT_NE(port_output.find("cannot listen"), std::string::npos) << port_output;
  // The first is still the one serving.
  EXPECT_EQ(raw_exchange(first.port(), http("GET", "/livez")).status, 200);
  EXPECT_FALSE(first.exited());
}

}  // namespace
}  // namespace pedonav::testing
