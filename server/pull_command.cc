#include "server/pull_command.h"

// Eigen before httplib: glibc's <resolv.h>, which httplib includes, defines _res as a macro, and
// Eigen's headers use _res as a parameter name.
// clang-format off
#include <Eigen/Core>
#include <httplib.h>
// clang-format on
#include <algorithm>
#include <chrono>
#include <nlohmann/json.hpp>
#include <optional>
#include <ostream>
#include <thread>
#include <vector>

#include "formats/field_error.h"
#include "formats/import_error.h"
#include "formats/linear_acceleration.h"
#include "formats/phyphox_remote.h"
#include "formats/plausibility.h"
#include "formats/text_fields.h"
#include "server/http_url.h"
#include "server/pull_sinks.h"

namespace pedonav::server {
namespace {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

constexpr double kProgressEveryS = 2.0;
constexpr double kMaxBackoffS = 2.0;  // between polls of a phone that does not answer

// The phone's web server. A fresh connection per request (httplib::Client's default): phyphox's
// server is reported to break on keep-alive.
class Phone {
 public:
  explicit Phone(const SplitUrl& url) : origin_(url.origin), client_(url.origin) {
    client_.set_connection_timeout(2, 0);
    client_.set_read_timeout(5, 0);
  }

  const std::string& origin() const { return origin_; }

  // The JSON answer to GET target; nullopt with `failure` set when the phone did not answer
  // (network, timeout, not 200). Throws FieldError when it answered with something not JSON.
  std::optional<json> get(const std::string& target, std::string& failure) {
    const httplib::Result result = client_.Get(target);
    if (!result) {
      failure = result.error() == httplib::Error::Connection ? "cannot connect"
                : result.error() == httplib::Error::Read     ? "no answer within 5 s"
                                                             : httplib::to_string(result.error());
      return std::nullopt;
    }
    if (result->status != 200) {
      failure = "HTTP " + std::to_string(result->status);
      return std::nullopt;
    }
    json answer = json::parse(result->body, nullptr, false);
    if (answer.is_discarded()) {
      throw formats::FieldError("", "the answer to " + target.substr(0, target.find('?')) +
                                        " is not JSON: is this phyphox's remote access?");
    }
    return answer;
  }

 private:
  std::string origin_;
  httplib::Client client_;
};

// Sleeps `seconds`, waking early when interrupted.
void nap(double seconds, const std::atomic<bool>& interrupted) {
  const auto until = Clock::now() + std::chrono::duration<double>(seconds);
  while (!interrupted.load() && Clock::now() < until) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// Holds the samples back until formats::UnitWatch has checked each sensor's first seconds: phyphox
// promises an accelerometer with gravity in m/s² and a gyroscope in rad/s, so a stream the check
// contradicts (no gravity, other units: another sensor in a custom experiment) is refused, not
// posted; a mere doubt (a fast turn) lets it pass, as an import does.
class UnitGate {
 public:
  // The samples that may go on (all of them once both streams were checked). Throws ImportError.
  explicit UnitGate(bool with_gyroscope) : with_gyroscope_(with_gyroscope) {}

  std::vector<core::Sample> pass(std::vector<core::Sample> samples, bool last) {
    if (decided()) return samples;
    watch_.add(samples);
    held_.insert(held_.end(), samples.begin(), samples.end());
    if (last) watch_.finish();
    if (!watch_.contradiction().empty()) {
      throw formats::ImportError("phyphox", 0, watch_.contradiction());
    }
    return decided() ? std::move(held_) : std::vector<core::Sample>{};
  }

  // The check's doubts (no refusal), once both streams were checked; then nothing.
  std::vector<std::string> take_notes() {
    if (!decided() || notes_taken_) return {};
    notes_taken_ = true;
    return watch_.warnings();
  }

 private:
  bool decided() const {
    return watch_.checked(core::Sensor::kAccelerometer) &&
           (!with_gyroscope_ || watch_.checked(core::Sensor::kGyroscope));
  }

  bool with_gyroscope_;
  bool notes_taken_ = false;
  formats::UnitWatch watch_;
  std::vector<core::Sample> held_;
};

void print_progress(const PullProgress& progress, double experiment_s, std::ostream& err) {
  err << "pedonav pull: t=" << formats::format_number("%.1f", experiment_s)
      << " s: " << progress.accelerometer_samples << " accelerometer, "
      << progress.gyroscope_samples << " gyroscope samples; " << progress.steps << " steps, "
      << formats::format_number("%.1f", progress.distance_m) << " m";
  if (progress.batches_waiting > 0) err << " (" << progress.batches_waiting << " batches waiting)";
  err << "\n" << std::flush;
}

std::optional<formats::PhyphoxBuffers> buffers_option(const std::string& list, const char* flag,
                                                      bool& ok, std::ostream& err) {
  if (list.empty()) return std::nullopt;
  std::optional<formats::PhyphoxBuffers> buffers = formats::parse_phyphox_buffers(list);
  if (!buffers) {
    err << "pedonav pull: " << flag << " '" << list
        << "': expected four buffer names X,Y,Z,TIME, e.g. accX,accY,accZ,acc_time\n";
    ok = false;
  }
  return buffers;
}

// Polls until the phone stops measuring, the phone stays away too long or `interrupted`; each poll
// hands the new samples to the sink. False when the pull cannot go on (reason on err).
class PullLoop {
 public:
  PullLoop(const PullOptions& options, Phone& phone, const formats::PhyphoxChannels& channels,
           PullSink& sink, const std::atomic<bool>& interrupted, std::ostream& err)
      : options_(options),
        phone_(phone),
        channels_(channels),
        sink_(sink),
        interrupted_(interrupted),
        err_(err),
        gate_(channels.gyroscope.has_value()) {}

  bool run() {
    auto last_progress = Clock::now();
    while (!interrupted_.load()) {
      std::optional<formats::PhyphoxReading> reading = poll();
      if (!reading) {
        if (away_for_s() > options_.give_up_s) {
          err_ << "pedonav pull: the phone has not answered for " << options_.give_up_s
               << " s; stopping with what was pulled\n";
          take(formats::PhyphoxReading{}, true);
          return false;  // not a clean stop: the walk may have gone on without us
        }
        nap(std::min(kMaxBackoffS, options_.interval_s * static_cast<double>(1 + failures_)),
            interrupted_);
        continue;
      }
      if (!session_.empty() && reading->session != session_) {
        err_ << "pedonav pull: the experiment was cleared or reloaded on the phone; stopping\n";
        break;
      }
      session_ = reading->session;
      const bool fresh = !reading->accelerometer.empty() || !reading->gyroscope.empty();
      if (!take(*reading, false)) return false;
      if (reading->measuring || fresh) {
        measured_ = true;
      } else if (measured_) {
        err_ << "pedonav pull: the phone stopped measuring\n";
        break;
      } else if (!waiting_said_) {
        err_ << "pedonav pull: waiting for the phone to start measuring (press play in phyphox)\n";
        waiting_said_ = true;
      }
      if (!sink_.flush(false, err_)) return false;
      if (seconds_since(last_progress) >= kProgressEveryS) {
        print_progress(sink_.progress(), experiment_s_, err_);
        last_progress = Clock::now();
      }
      nap(options_.interval_s, interrupted_);
    }
    return take(formats::PhyphoxReading{}, true);
  }

 private:
  std::optional<formats::PhyphoxReading> poll() {
    std::string failure;
    std::optional<json> answer =
        phone_.get(formats::phyphox_get_target(channels_, cursor_), failure);
    if (!answer) {
      if (failures_++ == 0) {
        away_since_ = Clock::now();
        err_ << "pedonav pull: " << phone_.origin() << " not answering (" << failure
             << "); retrying, and resuming from t=" << formats::format_number("%.3f", experiment_s_)
             << " s\n";
      }
      return std::nullopt;
    }
    if (failures_ > 0) {
      err_ << "pedonav pull: the phone answers again after "
           << formats::format_number("%.1f", away_for_s()) << " s\n";
    }
    failures_ = 0;
    formats::PhyphoxReading reading = formats::read_phyphox_get(*answer, channels_, cursor_);
    cursor_ = reading.next;
    if (cursor_.accelerometer_after_s) experiment_s_ = *cursor_.accelerometer_after_s;
    return reading;
  }

  double away_for_s() const { return failures_ > 0 ? seconds_since(away_since_) : 0.0; }

  bool take(const formats::PhyphoxReading& reading, bool last) {
    std::vector<core::Sample> accelerometer = reading.accelerometer;
    if (channels_.linear) {
      for (core::Sample& sample : accelerometer) sample = restorer_.restore(sample);
    }
    // In time order across the sensors: a poll after a backlog (the phone back on the network)
    // brings seconds of both, and batches cut by time must hold both sensors' seconds.
    std::vector<core::Sample> samples;
    samples.reserve(accelerometer.size() + reading.gyroscope.size());
    std::merge(accelerometer.begin(), accelerometer.end(), reading.gyroscope.begin(),
               reading.gyroscope.end(), std::back_inserter(samples),
               [](const core::Sample& a, const core::Sample& b) { return a.t_ns < b.t_ns; });
    try {
      sink_.add(gate_.pass(std::move(samples), last));
      for (const std::string& note : gate_.take_notes())
        err_ << "pedonav pull: note: " << note << "\n";
    } catch (const formats::ImportError& error) {
      err_ << "pedonav pull: " << error.what() << "\n";
      return false;
    }
    return true;
  }

  const PullOptions& options_;
  Phone& phone_;
  const formats::PhyphoxChannels& channels_;
  PullSink& sink_;
  const std::atomic<bool>& interrupted_;
  std::ostream& err_;
  UnitGate gate_;
  formats::GravityRestorer restorer_;  // for an experiment of linear acceleration
  formats::PhyphoxCursor cursor_;
  std::string session_;
  double experiment_s_ = 0.0;
  bool measured_ = false;
  bool waiting_said_ = false;
  int failures_ = 0;
  Clock::time_point away_since_;
};

// The experiment's buffers from /config, asked until the phone answers (or give_up_s).
std::optional<formats::PhyphoxChannels> read_channels(const PullOptions& options, Phone& phone,
                                                      const std::atomic<bool>& interrupted,
                                                      std::ostream& err) {
  bool ok = true;
  const auto accelerometer =
      buffers_option(options.accelerometer_buffers, "--accelerometer-buffers", ok, err);
  const auto gyroscope = buffers_option(options.gyroscope_buffers, "--gyroscope-buffers", ok, err);
  if (!ok) return std::nullopt;
  const auto start = Clock::now();
  bool said = false;
  while (!interrupted.load()) {
    std::string failure;
    if (std::optional<json> config = phone.get("/config", failure)) {
      return formats::phyphox_channels(*config, accelerometer, gyroscope);
    }
    if (!said) {
      err << "pedonav pull: " << phone.origin() << " not answering (" << failure
          << "); is phyphox's remote access on, and the phone on this network? Retrying\n";
      said = true;
    }
    if (seconds_since(start) > options.give_up_s) break;
    nap(kMaxBackoffS, interrupted);
  }
  err << "pedonav pull: no answer from " << phone.origin() << "\n";
  return std::nullopt;
}

}  // namespace

int run_pull(const PullOptions& options, const std::atomic<bool>& interrupted, std::ostream& out,
             std::ostream& err) {
  if (options.app != "phyphox") {
    err << "pedonav pull: unknown app '" << options.app << "'; expected phyphox\n";
    return 2;
  }
  if (options.server_url.empty() == options.out_dir.empty()) {
    err << "pedonav pull: give either --server URL (and --api-key KEY) or --out DIR\n";
    return 2;
  }
  const std::optional<SplitUrl> phone_url = split_url(options.phone_url);
  if (!phone_url || phone_url->origin.starts_with("https")) {
    err << "pedonav pull: cannot use the phone's URL '" << options.phone_url
        << "'; expected http://PHONE:8080 as phyphox shows it\n";
    return 2;
  }
  std::optional<SplitUrl> server_url;
  if (!options.server_url.empty()) {
    server_url = split_url(options.server_url);
    if (!server_url || server_url->path != "/") {
      err << "pedonav pull: cannot use the server URL '" << options.server_url
          << "'; expected http://host[:port] or https://host[:port], without a path\n";
      return 2;
    }
  }

  Phone phone(*phone_url);
  std::optional<formats::PhyphoxChannels> channels;
  try {
    channels = read_channels(options, phone, interrupted, err);
  } catch (const formats::FieldError& error) {
    err << "pedonav pull: phyphox /config" << error.pointer() << ": " << error.reason() << "\n";
    return 1;
  }
  if (!channels) return interrupted.load() ? 0 : 1;
  err << "pedonav pull: experiment '" << channels->title << "': accelerometer "
      << channels->accelerometer.x << "…" << channels->accelerometer.t
      << (channels->linear ? " (linear acceleration: gravity put back along the steps' bounce, "
                             "formats/linear_acceleration.h; the heading's tilt is a guess)"
                           : "")
      << ", "
      << (channels->gyroscope ? "gyroscope " + channels->gyroscope->x + "…" + channels->gyroscope->t
                              : std::string("no gyroscope (no heading: the track is straight)"))
      << "\n";

  const bool with_gyroscope = channels->gyroscope.has_value();
  std::unique_ptr<PullSink> sink = server_url
                                       ? open_server_sink({.url = server_url->origin,
                                                           .api_key = options.api_key,
                                                           .name = options.name,
                                                           .device_id = options.device_id,
                                                           .with_gyroscope = with_gyroscope},
                                                          out, err)
                                       : open_folder_sink(options.out_dir, with_gyroscope, err);
  if (!sink) return 1;

  bool pulled = false;
  try {
    pulled = PullLoop(options, phone, *channels, *sink, interrupted, err).run();
  } catch (const formats::FieldError& error) {
    err << "pedonav pull: phyphox /get" << error.pointer() << ": " << error.reason() << "\n";
  }
  const bool delivered = sink->flush(true, err);
  const PullProgress progress = sink->progress();
  out << "pulled " << progress.accelerometer_samples << " accelerometer and "
      << progress.gyroscope_samples << " gyroscope samples: " << progress.steps << " steps, "
      << formats::format_number("%.2f", progress.distance_m) << " m → " << sink->destination()
      << "\n";
  return pulled && delivered ? 0 : 1;
}

}  // namespace pedonav::server
