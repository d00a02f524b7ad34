// The real server on loopback: phones streaming batches, retries, live events, body limits and a
// restart that must continue every session bit for bit.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>

#include "core/simulator.h"
#include "formats/csv_writer.h"
#include "tests/api/service_fixture.h"
#include "tests/formats/test_files.h"
#include "tests/server/live_server.h"

namespace pedonav::server {
namespace {

namespace fs = std::filesystem;

// TMPDIR set for a scope (before any server thread starts), then put back.
class ScopedTmpdir {
 public:
  explicit ScopedTmpdir(const fs::path& path) {
    if (const char* value = std::getenv("TMPDIR")) saved_ = value;
    setenv("TMPDIR", path.c_str(), 1);
  }
  ~ScopedTmpdir() {
    if (saved_) {
      setenv("TMPDIR", saved_->c_str(), 1);
    } else {
      unsetenv("TMPDIR");
    }
  }
  ScopedTmpdir(const ScopedTmpdir&) = delete;
  ScopedTmpdir& operator=(const ScopedTmpdir&) = delete;

 private:
  std::optional<std::string> saved_;
};

class ServerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           (std::string("pedonav_server_") + info->name() + "_" + std::to_string(getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  static nlohmann::json post(httplib::Client& client, const std::string& path,
                             const nlohmann::json& body, int expected = 200) {
    const httplib::Result result = client.Post(path, body.dump(), "application/json");
    EXPECT_TRUE(result) << path << ": " << httplib::to_string(result.error());
    if (!result) return nullptr;
    EXPECT_EQ(result->status, expected) << path << ": " << result->body;
    return nlohmann::json::parse(result->body);
  }
  static nlohmann::json get(httplib::Client& client, const std::string& path) {
    const httplib::Result result = client.Get(path);
    EXPECT_TRUE(result && result->status == 200) << path;
    return result ? nlohmann::json::parse(result->body) : nullptr;
  }

  fs::path dir_;
  const core::SimulatedWalk walk_ = core::simulate_walk(core::corridor_scenario());
};

TEST_F(ServerTest, PhoneStreamsOneSecondBatchesOverOneConnection) {
  LiveServer server(dir_ / "db.sqlite");
  httplib::Client client = server.client();
  const std::string id =
      post(client, "/v1/sessions",
           {{"settings", {{"calibration", {{"preset", "saleh2012"}}}, {"step_length_m", 0.75}}}},
           201)["id"];
  const std::vector<nlohmann::json> batches = api::one_second_batches(walk_);
  for (std::size_t i = 0; i < batches.size(); ++i) {
    post(client, "/v1/sessions/" + id + "/batches", batches[i]);
    if (i == 10) {  // the phone lost the acknowledgement and sends the batch again
      EXPECT_TRUE(post(client, "/v1/sessions/" + id + "/batches", batches[i])["duplicate"]);
    }
  }
  post(client, "/v1/sessions/" + id + "/end", nlohmann::json::object());
  const nlohmann::json trajectory = get(client, "/v1/sessions/" + id + "/trajectory");
  EXPECT_NEAR(static_cast<double>(trajectory["points"].size()), 88.0, 1.0);
  EXPECT_NEAR(trajectory["points"].back()["position_m"]["y"].get<double>(), 66.0, 2.0);
  EXPECT_EQ(get(client, "/v1/sessions/" + id)["batches"], batches.size());
  const httplib::Result health = client.Get("/readyz");
  ASSERT_TRUE(health);
  EXPECT_EQ(health->status, 200);
}

TEST_F(ServerTest, EventStreamDeliversEveryStepAndResumesAfterLastEventId) {
  LiveServer server(dir_ / "db.sqlite");
  httplib::Client client = server.client();
  const std::string id = post(client, "/v1/sessions", nlohmann::json::object(), 201)["id"];

  std::vector<std::uint64_t> ids;
  std::atomic<bool> connected = false;
  std::thread listener([&] {
    httplib::Client events = server.client();
    std::string buffer;
    events.Get("/v1/sessions/" + id + "/events", [&](const char* data, std::size_t length) {
      connected = true;
      buffer.append(data, length);
      for (std::size_t at; (at = buffer.find("\n\n")) != std::string::npos;) {
        const std::string event = buffer.substr(0, at);
        buffer.erase(0, at + 2);
        if (event.starts_with("id: ")) ids.push_back(std::stoull(event.substr(4)));
      }
      return ids.size() < 40;  // enough: hang up
    });
  });
  for (int i = 0; i < 2000 && !connected; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  EXPECT_TRUE(connected)
      << "the event stream did not connect within 10 s";  // (the thread joins below)
  for (const nlohmann::json& batch : api::one_second_batches(walk_)) {
    post(client, "/v1/sessions/" + id + "/batches", batch);
  }
  listener.join();
  ASSERT_EQ(ids.size(), 40u);
  for (std::size_t i = 0; i < ids.size(); ++i) EXPECT_EQ(ids[i], i);

  // Reconnecting with Last-Event-ID continues after it; the ended session closes the stream.
  post(client, "/v1/sessions/" + id + "/end", nlohmann::json::object());
  httplib::Client resumed = server.client();
  std::string body;
  resumed.Get("/v1/sessions/" + id + "/events", {{"Last-Event-ID", "79"}},
              [&](const char* data, std::size_t length) {
                body.append(data, length);
                return true;
              });
  EXPECT_EQ(body.find("id: 79\n"), std::string::npos);
  EXPECT_NE(body.find("id: 80\n"), std::string::npos);
  EXPECT_NE(body.find("event: end"), std::string::npos);
}

using formats::testing::gzip;

// Sends one raw HTTP/1.1 request over a new loopback connection and returns the status line.
std::string raw_status_line(int port, const std::string& request) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_port = htons(static_cast<std::uint16_t>(port));
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  std::string answer;
  if (::connect(fd, reinterpret_cast<const sockaddr*>(&address), sizeof address) == 0 &&
      ::send(fd, request.data(), request.size(), 0) == static_cast<ssize_t>(request.size())) {
    char buffer[4096];
    ssize_t n = 0;
    while (answer.find("\r\n") == std::string::npos &&
           (n = ::recv(fd, buffer, sizeof buffer, 0)) > 0) {
      answer.append(buffer, static_cast<std::size_t>(n));
    }
  }
  ::close(fd);
  return answer.substr(0, answer.find("\r\n"));
}

TEST_F(ServerTest, PostWithoutAnyBodyHeadersHasAnEmptyBody) {
  LiveServer server(dir_ / "db.sqlite");
  // What `curl -X POST URL` sends: no Content-Length, no Transfer-Encoding.
  EXPECT_EQ(raw_status_line(server.port(),
                            "POST /v1/sessions HTTP/1.1\r\nHost: localhost\r\n"
                            "Connection: close\r\n\r\n"),
            "HTTP/1.1 201 Created");
  httplib::Client client = server.client();
  EXPECT_EQ(get(client, "/v1/sessions")["sessions"].size(), 1u);
}

TEST_F(ServerTest, ChunkedAndGzipBodiesAreCountedAgainstTheLimit) {
  ServeConfig config;
  config.max_body_bytes = 64 * 1024;
  LiveServer server(dir_ / "db.sqlite", config);
  httplib::Client client = server.client();
  const std::string id = post(client, "/v1/sessions", nlohmann::json::object(), 201)["id"];
  // 300 KB of valid JSON: a batch padded with whitespace.
  const std::string big = R"({"seq": 0, "accelerometer": [)" + std::string(300'000, ' ') + "]}";

  const httplib::Result plain =
      client.Post("/v1/sessions/" + id + "/batches", big, "application/json");
  ASSERT_TRUE(plain);
  EXPECT_EQ(plain->status, 413);

  httplib::Client chunked_client = server.client();
  const httplib::Result chunked = chunked_client.Post(
      "/v1/sessions/" + id + "/batches",
      [&](std::size_t offset, httplib::DataSink& sink) {
        const std::size_t n = std::min<std::size_t>(8192, big.size() - offset);
        sink.write(big.data() + offset, n);
        if (offset + n == big.size()) sink.done();
        return true;
      },
      "application/json");
  ASSERT_TRUE(chunked);
  EXPECT_EQ(chunked->status, 413);

  // 300 KB inflate from ~1 KB on the wire.
  const std::string compressed = gzip(big);
  ASSERT_LT(compressed.size(), config.max_body_bytes);
  httplib::Client gzip_client = server.client();
  const httplib::Result inflated =
      gzip_client.Post("/v1/sessions/" + id + "/batches", {{"Content-Encoding", "gzip"}},
                       compressed, "application/json");
  ASSERT_TRUE(inflated);
  EXPECT_EQ(inflated->status, 413);

  // A small gzip batch is accepted, and none of the refused ones left anything behind.
  httplib::Client ok_client = server.client();
  const std::string small = R"({"seq": 0, "accelerometer": [[1000, 0, 0, 9.8]]})";
  const httplib::Result accepted =
      ok_client.Post("/v1/sessions/" + id + "/batches", {{"Content-Encoding", "gzip"}}, gzip(small),
                     "application/json");
  ASSERT_TRUE(accepted);
  EXPECT_EQ(accepted->status, 200) << accepted->body;
  EXPECT_EQ(get(ok_client, "/v1/sessions/" + id)["samples"], 1);
}

TEST_F(ServerTest, UploadsStopAtTheLimitAfterInflatingAndLeaveNoTemporaryFiles) {
  ServeConfig config;
  config.max_upload_bytes = 1 << 20;
  LiveServer server(dir_ / "db.sqlite", config);
  httplib::Client client = server.client();
  const auto spooled = [] {
    std::size_t folders = 0;
    const std::string prefix = "pedonav-upload-" + std::to_string(getpid()) + "-";
    for (const auto& entry :
         std::filesystem::directory_iterator(std::filesystem::temp_directory_path())) {
      folders += entry.path().filename().string().starts_with(prefix) ? 1u : 0u;
    }
    return folders;
  };
  const auto upload = [&](const std::string& part) {
    const std::string id = post(client, "/v1/sessions", nlohmann::json::object(), 201)["id"];
    const std::string body =
        "--b\r\nContent-Disposition: form-data; name=\"recording\"; filename=\"r.csv\"\r\n\r\n" +
        part + "\r\n--b--\r\n";
    return client.Post("/v1/sessions/" + id + "/recording", {{"Content-Encoding", "gzip"}},
                       gzip(body), "multipart/form-data; boundary=b");
  };
  // 2 MB of zeros inflate from 2 KB on the wire: refused at the limit, held no further than it.
  const httplib::Result bomb = upload(std::string(2 << 20, '0'));
  ASSERT_TRUE(bomb);
  EXPECT_EQ(bomb->status, 413) << bomb->body;
  EXPECT_EQ(spooled(), 0u);

  std::ostringstream csv;
  csv << "t,x,y,z\n";
  for (int i = 0; i < 500; ++i) csv << i * 0.02 << ",0.1,0.2," << (i % 25 < 5 ? 11.0 : 9.8) << "\n";
  const httplib::Result accepted = upload(csv.str());
  ASSERT_TRUE(accepted);
  EXPECT_EQ(accepted->status, 200) << accepted->body;
  EXPECT_EQ(nlohmann::json::parse(accepted->body)["samples"], 500);
  EXPECT_EQ(spooled(), 0u);
}

// Uploads are held in memory while they are read: one without a good key is refused from its
// headers, before a byte of its body is read, and at most 1 GiB of them are read at once.
TEST_F(ServerTest, UploadsAreRefusedBeforeTheirBodyWithoutAKeyOrRoomInMemory) {
  const std::string headers =
      "POST /v1/sessions/s1/recording HTTP/1.1\r\nHost: x\r\n"
      "Content-Type: multipart/form-data; boundary=b\r\nContent-Length: 100000000\r\n";
  {
    LiveServer keyed(dir_ / "keyed.sqlite", {}, api::ApiKeys::parse("alice:0123456789abcdef"));
    // Were the body read first, this would wait for 100 MB that never come.
    EXPECT_EQ(raw_status_line(keyed.port(), headers + "\r\n"), "HTTP/1.1 401 Unauthorized");
    EXPECT_EQ(raw_status_line(keyed.port(), headers + "Authorization: Bearer wrong\r\n\r\n"),
              "HTTP/1.1 401 Unauthorized");
  }
  ServeConfig config;
  config.max_upload_bytes = std::size_t{1} << 30;  // one such upload at a time
  LiveServer server(dir_ / "db.sqlite", config);
  // An upload whose body is being read: its headers and the first bytes of a 100 MB body.
  const std::string started =
      headers + "\r\n--b\r\nContent-Disposition: form-data; name=\"recording\"\r\n\r\nt,x";
  const auto start_reading = [&] {
    const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in address{};
    address.sin_family = AF_INET;
    address.sin_port = htons(static_cast<std::uint16_t>(server.port()));
    address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    EXPECT_EQ(::connect(fd, reinterpret_cast<const sockaddr*>(&address), sizeof address), 0);
    EXPECT_EQ(::send(fd, started.data(), started.size(), 0), static_cast<ssize_t>(started.size()));
    return fd;
  };
  const auto answered = [](int fd) {  // the server wrote something back (or hung up)
    pollfd readable{.fd = fd, .events = POLLIN, .revents = 0};
    return ::poll(&readable, 1, 0) > 0;
  };
  const std::string small =
      "--b\r\nContent-Disposition: form-data; name=\"other\"\r\n\r\nx\r\n--b--\r\n";
  const std::string next =
      "POST /v1/sessions/s1/recording HTTP/1.1\r\nHost: x\r\n"
      "Content-Type: multipart/form-data; boundary=b\r\nContent-Length: " +
      std::to_string(small.size()) + "\r\n\r\n" + small;
  // Until the server holds the first upload's slot, the next upload is admitted (and refused 400
  // for its missing parts); from then on it is refused 503. Polled for up to 30 s (ASan under load
  // is slow). Should a probe have held the slot when the first arrived, the first was refused:
  // it is sent again.
  int reading = start_reading();
  std::string status;
  for (int attempt = 0; attempt < 3000; ++attempt) {
    status = raw_status_line(server.port(), next);
    if (status == "HTTP/1.1 503 Service Unavailable") break;
    if (answered(reading)) {
      ::close(reading);
      reading = start_reading();
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_EQ(status, "HTTP/1.1 503 Service Unavailable");
  EXPECT_FALSE(answered(reading)) << "the first upload is still being read";
  ::close(reading);
  // Once the first is gone, the next is read, then routed: the handler finds no accelerometer or
  // recording part.
  for (int attempt = 0; attempt < 3000; ++attempt) {
    status = raw_status_line(server.port(), next);
    if (status != "HTTP/1.1 503 Service Unavailable") break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_EQ(status, "HTTP/1.1 400 Bad Request");
}

// The importers read an upload's parts as bytes: with TMPDIR a path that is not a folder (and
// cannot become one), where no temporary file can be made, two CSV parts and a phyphox ZIP in a
// recording part are imported all the same, and an error names the part.
TEST_F(ServerTest, UploadsNeedNoTemporaryFolder) {
  const fs::path not_a_folder = dir_ / "file";
  formats::testing::write_file(not_a_folder, "x");
  const ScopedTmpdir tmpdir(not_a_folder / "tmp");
  std::error_code no_temp;
  EXPECT_TRUE(fs::temp_directory_path(no_temp).empty() && no_temp)
      << "the temporary folder should be unusable";

  std::ostringstream accel;
  std::ostringstream gyro;
  formats::write_csv_stream(accel, walk_.accelerometer);
  formats::write_csv_stream(gyro, walk_.gyroscope);
  const std::string zip = formats::testing::zip_archive(
      {{"Accelerometer.csv", api::phyphox_acceleration_csv(walk_.accelerometer)}});
  {
    LiveServer server(dir_ / "db.sqlite");
    httplib::Client client = server.client();
    const auto upload = [&](const nlohmann::json& session,
                            const httplib::MultipartFormDataItems& parts) {
      const std::string id = post(client, "/v1/sessions", session, 201)["id"];
      return client.Post("/v1/sessions/" + id + "/recording", parts);
    };
    const httplib::Result two_files =
        upload(nlohmann::json::object(), {{"accelerometer", accel.str(), "a.csv", "text/csv"},
                                          {"gyroscope", gyro.str(), "g.csv", "text/csv"}});
    const httplib::Result recording = upload({{"settings", {{"gyroscope", false}}}},
                                             {{"recording", zip, "export.zip", "application/zip"}});
    const httplib::Result broken =
        upload(nlohmann::json::object(),
               {{"accelerometer", "t,x,y,z\n0,0,0,9.8\n0.01,0,oops,9.8\n", "a.csv", "text/csv"}});
    for (const httplib::Result* result : {&two_files, &recording}) {
      ASSERT_TRUE(*result);
      EXPECT_EQ((*result)->status, 200) << (*result)->body;
      const nlohmann::json session = nlohmann::json::parse((*result)->body);
      EXPECT_EQ(session["status"], "ended");
      EXPECT_NEAR(session["summary"]["steps"].get<double>(), 88.0, 1.0);
    }
    ASSERT_TRUE(broken);
    EXPECT_EQ(broken->status, 422);
    EXPECT_NE(broken->body.find("accelerometer:3: "), std::string::npos) << broken->body;
  }
}

// Steps of a session in memory come from its pipeline, those of one not loaded from the store:
// every page reads the same either way.
TEST_F(ServerTest, StepsFromMemoryAndFromTheStoreAreTheSame) {
  const std::vector<std::string> pages = {"/steps?limit=10000", "/steps?since=10&limit=5",
                                          "/trajectory", "/trajectory?since=80&limit=3",
                                          "/steps?since=100000"};
  std::string id;
  std::vector<std::string> from_memory;
  {
    LiveServer server(dir_ / "db.sqlite");
    httplib::Client client = server.client();
    id = post(client, "/v1/sessions", nlohmann::json::object(), 201)["id"];
    for (const nlohmann::json& batch : api::one_second_batches(walk_)) {
      post(client, "/v1/sessions/" + id + "/batches", batch);
    }
    for (const std::string& page : pages) {
      from_memory.push_back(get(client, "/v1/sessions/" + id + page).dump());
    }
  }
  LiveServer server(dir_ / "db.sqlite");  // the session is not loaded until a batch or an end
  httplib::Client client = server.client();
  for (std::size_t i = 0; i < pages.size(); ++i) {
    EXPECT_EQ(get(client, "/v1/sessions/" + id + pages[i]).dump(), from_memory[i]) << pages[i];
  }
  EXPECT_GT(nlohmann::json::parse(from_memory[0])["steps"].size(), 80u);
}

TEST_F(ServerTest, RestartContinuesSessionsBitForBit) {
  const std::vector<nlohmann::json> batches = api::one_second_batches(walk_);
  const std::size_t half = batches.size() / 2;
  std::string interrupted;
  std::string uninterrupted;
  {
    LiveServer server(dir_ / "db.sqlite");
    httplib::Client client = server.client();
    interrupted = post(client, "/v1/sessions", nlohmann::json::object(), 201)["id"];
    uninterrupted = post(client, "/v1/sessions", nlohmann::json::object(), 201)["id"];
    for (std::size_t i = 0; i < half; ++i) {
      post(client, "/v1/sessions/" + interrupted + "/batches", batches[i]);
    }
  }  // stopped: nothing of the session is in memory any more
  {
    LiveServer server(dir_ / "db.sqlite");
    httplib::Client client = server.client();
    for (std::size_t i = half; i < batches.size(); ++i) {
      post(client, "/v1/sessions/" + interrupted + "/batches", batches[i]);
    }
    for (const nlohmann::json& batch : batches) {
      post(client, "/v1/sessions/" + uninterrupted + "/batches", batch);
    }
    const nlohmann::json a = get(client, "/v1/sessions/" + interrupted + "/steps?limit=10000");
    const nlohmann::json b = get(client, "/v1/sessions/" + uninterrupted + "/steps?limit=10000");
    EXPECT_GT(a["steps"].size(), 80u);
    EXPECT_EQ(a["steps"].dump(), b["steps"].dump());  // every double, bit for bit
    EXPECT_EQ(get(client, "/v1/sessions/" + interrupted)["summary"].dump(),
              get(client, "/v1/sessions/" + uninterrupted)["summary"].dump());
  }
}

}  // namespace
}  // namespace pedonav::server
