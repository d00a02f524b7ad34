#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/sample.h"

namespace pedonav::formats {

// phyphox's remote access (the phone serves HTTP while "Allow remote access" is on), as data:
// which of the experiment's buffers hold the sensors, the /get query for what was measured after a
// time, and its answer as canonical samples. No HTTP here: server/pull_command.cc does the polling.
// Errors are FieldError with the JSON pointer of the value that cannot be used.

// The buffers of one three-axis sensor: x, y, z and the time column they share (experiment
// seconds).
struct PhyphoxBuffers {
  std::string x, y, z, t;
};

// "accX,accY,accZ,acc_time" → buffers; nullopt unless exactly four non-empty names.
std::optional<PhyphoxBuffers> parse_phyphox_buffers(const std::string& list);

struct PhyphoxChannels {
  std::string title;  // the experiment's, for messages
  PhyphoxBuffers accelerometer;
  // The accelerometer buffers hold linear acceleration ("Acceleration (without g)"): gravity is to
  // be put back (formats/linear_acceleration.h) before the samples are used.
  bool linear = false;
  std::optional<PhyphoxBuffers> gyroscope;  // absent: no heading
};

// The accelerometer (with g) and gyroscope buffers of the experiment described by a /config answer:
// from its sensor `inputs` ({"source": "accelerometer", "outputs": [{"x": "accX"}, …, {"t":
// "acc_time"}]}) when it lists them, else from the buffer names phyphox's own experiments use
// (accX…acc_time, gyrX…gyr_time). `accelerometer` / `gyroscope`, when given, override the choice.
// An experiment of linear acceleration ("Acceleration (without g)", the input
// "linear_acceleration", linX…lin_time) gives its buffers with `linear` set. Throws FieldError
// naming what is missing.
PhyphoxChannels phyphox_channels(const nlohmann::json& config,
                                 const std::optional<PhyphoxBuffers>& accelerometer,
                                 const std::optional<PhyphoxBuffers>& gyroscope);

// What to fetch next: the samples after these experiment times (nullopt: everything so far).
struct PhyphoxCursor {
  std::optional<double> accelerometer_after_s;
  std::optional<double> gyroscope_after_s;
};

// The /get path and query for the cursor: "/get?accX=12.5%7Cacc_time&…&acc_time=12.5&gyrX=…".
std::string phyphox_get_target(const PhyphoxChannels& channels, const PhyphoxCursor& cursor);

struct PhyphoxReading {
  std::vector<core::Sample> accelerometer;  // after the cursor, t strictly increasing
  std::vector<core::Sample> gyroscope;
  PhyphoxCursor next;      // the cursor for the following /get (the last time seen per sensor)
  bool measuring = false;  // status.measuring: false once the user pressed pause (or before play)
  std::string session;     // status.session: changes when the experiment is cleared or reloaded
  std::uint64_t skipped = 0;  // samples with a null (NaN) time or value
};

// A /get answer ({"buffer": {"accX": {"buffer": [...]}, …}, "status": {"measuring": true, …}}) read
// for `cursor`. The columns of one sensor are cut to the shortest (the phone may have appended to
// one between reading the others; the rest comes with the next /get). Times are experiment seconds,
// as in phyphox's CSV export: t_ns = round(t_s · 1e9), the clock read_phyphox uses.
PhyphoxReading read_phyphox_get(const nlohmann::json& answer, const PhyphoxChannels& channels,
                                const PhyphoxCursor& cursor);

}  // namespace pedonav::formats
