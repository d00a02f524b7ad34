#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "core/sample.h"

namespace pedonav::formats {

// Which accelerometer sign convention a push uses: iOS's is opposite to Android's on all three
// axes unless the user turned on "Standardise Units & Frames"; the push does not say.
enum class PushPlatform { kDetect, kIos, kAndroid };

// One message of Sensor Logger's HTTP push, in canonical samples:
// {"messageId": 17, "sessionId": "<uuid>", "deviceId": "<uuid>", "payload": [{"name":
// "accelerometer", "time": <epoch ns>, "values": {"x": …, "y": …, "z": …}}, …]}.
struct SensorLoggerMessage {
  std::int64_t message_id = 0;
  std::string session_id;
  std::string device_id;
  bool test = false;  // "Tap to test pushing": payload[0].name == "test"
  // Accelerometer with gravity (m/s², Android signs), then gyroscope (rad/s), each in time order.
  std::vector<core::Sample> samples;
  std::vector<std::string> notes;  // the units and sign conventions decided, for people
};

// Parses and converts one message. Readings are dispatched on their name: `totalacceleration`
// (Android, with gravity) is the accelerometer when present, else `accelerometer` (gravity
// removed) plus `gravity` at the same time (linear between gravity readings otherwise);
// `gyroscope`; `orientation` (qw, qx, qy, qz) tells the sign convention by the direction of up
// against the acceleration at rest, unless `platform` says it. g units are detected from
// |gravity|. Other readings are ignored. `time` is epoch nanoseconds, an integer (or a double).
// Throws FieldError with the JSON pointer of what cannot be used (kMalformed: not JSON).
SensorLoggerMessage parse_sensorlogger_message(std::string_view body, PushPlatform platform);

}  // namespace pedonav::formats
