#include "server/pull_sinks.h"

// Eigen before httplib: glibc's <resolv.h>, which httplib includes, defines _res as a macro, and
// Eigen's headers use _res as a parameter name.
// clang-format off
#include <Eigen/Core>
#include <httplib.h>
// clang-format on
#include <chrono>
#include <deque>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <ostream>
#include <thread>
#include <vector>

#include "core/pipeline.h"
#include "formats/csv_writer.h"

namespace pedonav::server {
namespace {

using nlohmann::json;

constexpr std::int64_t kBatchSpanNs = 1'000'000'000;  // a batch per second of samples
constexpr std::size_t kMaxBatchSamples = 10'000;      // well under the server's 50,000 a batch

unsigned expected_sensors(bool with_gyroscope) {
  unsigned sensors = 1u << static_cast<unsigned>(core::Sensor::kAccelerometer);
  if (with_gyroscope) sensors |= 1u << static_cast<unsigned>(core::Sensor::kGyroscope);
  return sensors;
}

class FolderSink final : public PullSink {
 public:
  FolderSink(std::filesystem::path dir, bool with_gyroscope)
      : dir_(std::move(dir)),
        with_gyroscope_(with_gyroscope),
        pipeline_(settings(with_gyroscope)) {}

  bool open(std::ostream& err) {
    std::error_code error;
    std::filesystem::create_directories(dir_, error);
    if (error) {
      err << "pedonav pull: cannot create " << dir_.string() << ": " << error.message() << "\n";
      return false;
    }
    accelerometer_.open(dir_ / "accelerometer.csv");
    formats::write_csv_header(accelerometer_);
    if (with_gyroscope_) {
      gyroscope_.open(dir_ / "gyroscope.csv");
      formats::write_csv_header(gyroscope_);
    } else {
      std::filesystem::remove(dir_ / "gyroscope.csv", error);  // an earlier pull's, not this one's
    }
    return written(err);
  }

  void add(std::span<const core::Sample> samples) override {
    for (const core::Sample& sample : samples) {
      const bool gyroscope = sample.sensor == core::Sensor::kGyroscope;
      if (gyroscope && !with_gyroscope_) continue;
      formats::write_csv_rows(gyroscope ? gyroscope_ : accelerometer_, {&sample, 1});
      ++(gyroscope ? progress_.gyroscope_samples : progress_.accelerometer_samples);
    }
    pipeline_.add(samples);
  }

  bool flush(bool final, std::ostream& err) override {
    accelerometer_.flush();
    if (with_gyroscope_) gyroscope_.flush();
    if (final) pipeline_.finish();
    const core::PipelineSummary summary = pipeline_.summary();
    progress_.steps = summary.steps;
    progress_.distance_m = summary.distance_m;
    return written(err);
  }

  PullProgress progress() const override { return progress_; }
  std::string destination() const override { return dir_.string(); }

 private:
  static core::PipelineSettings settings(bool with_gyroscope) {
    core::PipelineSettings settings = core::settings_for(core::Mode::kDefault);
    settings.merge.expected_sensors = expected_sensors(with_gyroscope);
    return settings;
  }

  bool written(std::ostream& err) const {
    if (accelerometer_ && (!with_gyroscope_ || gyroscope_)) return true;
    err << "pedonav pull: cannot write the CSV files in " << dir_.string() << "\n";
    return false;
  }

  std::filesystem::path dir_;
  bool with_gyroscope_;
  std::ofstream accelerometer_;
  std::ofstream gyroscope_;
  core::Pipeline pipeline_;
  PullProgress progress_;
};

class ServerSink final : public PullSink {
 public:
  explicit ServerSink(const ServerSinkOptions& options) : options_(options), client_(options.url) {
    client_.set_connection_timeout(3, 0);
    client_.set_read_timeout(30, 0);
    client_.set_write_timeout(30, 0);
    if (!options.api_key.empty()) client_.set_bearer_token_auth(options.api_key);
  }

  bool create_session(std::ostream& out, std::ostream& err) {
    json body = {{"settings", {{"gyroscope", options_.with_gyroscope}}}};
    if (!options_.name.empty()) body["name"] = options_.name;
    if (!options_.device_id.empty()) body["device_id"] = options_.device_id;
    const httplib::Result result = client_.Post("/v1/sessions", body.dump(), "application/json");
    if (!result) {
      err << "pedonav pull: " << options_.url << ": no answer ("
          << httplib::to_string(result.error()) << ")\n";
      return false;
    }
    if (result->status != 201) return refused("creating the session", *result, err);
    const json session = json::parse(result->body, nullptr, false);
    if (!session.is_object() || !session.contains("id") || !session["id"].is_string()) {
      err << "pedonav pull: " << options_.url << " answered the new session without an id\n";
      return false;
    }
    session_id_ = session["id"].get<std::string>();
    out << "session " << session_id_ << " on " << options_.url << "\n" << std::flush;
    return true;
  }

  void add(std::span<const core::Sample> samples) override {
    for (const core::Sample& sample : samples) {
      const bool gyroscope = sample.sensor == core::Sensor::kGyroscope;
      if (gyroscope && !options_.with_gyroscope) continue;
      if (pending_.empty()) pending_first_t_ns_ = sample.t_ns;
      pending_.push_back(sample);
      ++(gyroscope ? progress_.gyroscope_samples : progress_.accelerometer_samples);
      if (sample.t_ns - pending_first_t_ns_ >= kBatchSpanNs ||
          pending_.size() >= kMaxBatchSamples) {
        cut_batch();
      }
    }
  }

  bool flush(bool final, std::ostream& err) override {
    if (final && !pending_.empty()) cut_batch();
    const auto deadline = std::chrono::steady_clock::now() +
                          std::chrono::duration<double>(final ? options_.final_retry_s : 0.0);
    for (;;) {
      const Sent sent = send_queued(err);
      if (sent == Sent::kRefused) return false;
      if (sent == Sent::kAll) break;
      if (!final) return true;  // the server is away: try again at the next flush
      if (std::chrono::steady_clock::now() >= deadline) {
        err << "pedonav pull: " << queue_.size() << " batches not delivered to " << options_.url
            << " (they are lost with this process)\n";
        return false;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(500));
    }
    if (!final) return true;
    const httplib::Result result = client_.Post(session_path() + "/end", "", "application/json");
    if (!result || result->status != 200) {
      if (result) return refused("ending the session", *result, err);
      err << "pedonav pull: could not end the session: " << httplib::to_string(result.error())
          << "\n";
      return false;
    }
    return true;
  }

  PullProgress progress() const override {
    PullProgress progress = progress_;
    progress.batches_waiting = queue_.size();
    return progress;
  }
  std::string destination() const override {
    return "session " + session_id_ + " on " + options_.url;
  }

 private:
  enum class Sent { kAll, kServerAway, kRefused };

  std::string session_path() const { return "/v1/sessions/" + session_id_; }

  void cut_batch() {
    json batch = {{"seq", next_seq_++}, {"accelerometer", json::array()}};
    if (options_.with_gyroscope) batch["gyroscope"] = json::array();
    for (const core::Sample& sample : pending_) {
      batch[std::string(core::sensor_name(sample.sensor))].push_back(
          {sample.t_ns, sample.value.x(), sample.value.y(), sample.value.z()});
    }
    queue_.push_back(batch.dump());
    pending_.clear();
  }

  Sent send_queued(std::ostream& err) {
    while (!queue_.empty()) {
      const httplib::Result result =
          client_.Post(session_path() + "/batches", queue_.front(), "application/json");
      const bool answered = result && result->status < 500 && result->status != 429;
      if (!answered) {
        if (!away_) {
          err << "pedonav pull: " << options_.url << " not answering ("
              << (result ? std::to_string(result->status) : httplib::to_string(result.error()))
              << "); keeping the batches until it does\n";
        }
        away_ = true;
        return Sent::kServerAway;
      }
      if (result->status != 200 && result->status != 201) {
        refused("a batch", *result, err);
        return Sent::kRefused;
      }
      if (away_) err << "pedonav pull: " << options_.url << " answers again\n";
      away_ = false;
      const json ack = json::parse(result->body, nullptr, false);
      if (ack.is_object() && ack.contains("steps") && ack["steps"].is_number_unsigned()) {
        progress_.steps = ack["steps"].get<std::uint64_t>();
      }
      if (ack.is_object() && ack.contains("distance_m") && ack["distance_m"].is_number()) {
        progress_.distance_m = ack["distance_m"].get<double>();
      }
      queue_.pop_front();
    }
    return Sent::kAll;
  }

  // A 4xx: the problem's detail, so the user sees what the server objects to.
  bool refused(const char* what, const httplib::Response& response, std::ostream& err) const {
    const json problem = json::parse(response.body, nullptr, false);
    err << "pedonav pull: " << options_.url << " refused " << what << ": " << response.status;
    if (problem.is_object() && problem.contains("detail") && problem["detail"].is_string()) {
      err << " " << problem["detail"].get<std::string>();
    }
    err << "\n";
    return false;
  }

  ServerSinkOptions options_;
  httplib::Client client_;
  std::string session_id_;
  std::vector<core::Sample> pending_;
  std::int64_t pending_first_t_ns_ = 0;
  std::deque<std::string> queue_;  // batch bodies, oldest first
  std::uint64_t next_seq_ = 0;
  bool away_ = false;
  PullProgress progress_;
};

}  // namespace

std::unique_ptr<PullSink> open_folder_sink(const std::string& dir, bool with_gyroscope,
                                           std::ostream& err) {
  auto sink = std::make_unique<FolderSink>(dir, with_gyroscope);
  if (!sink->open(err)) return nullptr;
  return sink;
}

std::unique_ptr<PullSink> open_server_sink(const ServerSinkOptions& options, std::ostream& out,
                                           std::ostream& err) {
  auto sink = std::make_unique<ServerSink>(options);
  if (!sink->create_session(out, err)) return nullptr;
  return sink;
}

}  // namespace pedonav::server
