#pragma once

#include <cstdint>
#include <iosfwd>
#include <memory>
#include <span>
#include <string>

#include "core/sample.h"

namespace pedonav::server {

// Where `pedonav pull` puts what it pulls from a phone, and what it has made of it so far.
struct PullProgress {
  std::uint64_t accelerometer_samples = 0;
  std::uint64_t gyroscope_samples = 0;
  std::uint64_t steps = 0;
  double distance_m = 0.0;
  std::uint64_t batches_waiting = 0;  // server: cut but not yet acknowledged
};

class PullSink {
 public:
  virtual ~PullSink() = default;
  // Samples of both sensors, each sensor in time order and after what it was given before.
  virtual void add(std::span<const core::Sample> samples) = 0;
  // Hands on what is due (final: everything, then ends the session). False: it cannot go on, the
  // reason written to err.
  virtual bool flush(bool final, std::ostream& err) = 0;
  virtual PullProgress progress() const = 0;
  virtual std::string destination() const = 0;  // for the last line: the folder, or the session
};

// DIR/accelerometer.csv and DIR/gyroscope.csv (with_gyroscope) in the two-file CSV format, written
// as samples arrive, so `pedonav process --accelerometer DIR/accelerometer.csv --gyroscope
// DIR/gyroscope.csv` reads the pull; progress from the default pipeline run alongside. nullptr,
// the reason in err, when the folder cannot be written.
std::unique_ptr<PullSink> open_folder_sink(const std::string& dir, bool with_gyroscope,
                                           std::ostream& err);

// A new session on a pedonav server (POST /v1/sessions, Bearer api_key when not empty) that gets
// a batch (seq 0, 1, …) for about every second of samples. A batch the server does not answer
// (network, 5xx) stays queued and is posted again at the next flush: seq makes the retry
// idempotent. A 4xx answer stops the pull. Progress from the acknowledgements.
struct ServerSinkOptions {
  std::string url;  // http(s)://host:port
  std::string api_key;
  std::string name;
  std::string device_id;
  bool with_gyroscope = true;
  double final_retry_s = 30.0;  // how long the final flush keeps retrying an unanswered batch
};
std::unique_ptr<PullSink> open_server_sink(const ServerSinkOptions& options, std::ostream& out,
                                           std::ostream& err);

}  // namespace pedonav::server
