#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string_view>

namespace pedonav::core {

// The sensors a phone streams. Values are in the canonical units below.
enum class Sensor : std::uint8_t { kAccelerometer, kGyroscope, kMagnetometer };
inline constexpr int kSensorCount = 3;

constexpr std::string_view sensor_name(Sensor sensor) {
  switch (sensor) {
    case Sensor::kAccelerometer:
      return "accelerometer";
    case Sensor::kGyroscope:
      return "gyroscope";
    case Sensor::kMagnetometer:
      return "magnetometer";
  }
  return "unknown";
}

// One canonical reading, produced once by an importer; nothing downstream guesses units.
// - t_ns: integer nanoseconds on the sensor clock (any epoch, monotone per sensor).
// - accelerometer: m/s² in the body frame *including* gravity, Android sign convention
//   (+9.81 on +z when the phone lies face up).
// - gyroscope: rad/s in the body frame, right-handed.
// - magnetometer: µT in the body frame.
// Body frame (Android): x to the right of the screen, y to its top, z out of the screen.
struct Sample {
  std::int64_t t_ns = 0;
  Sensor sensor = Sensor::kAccelerometer;
  Eigen::Vector3d value = Eigen::Vector3d::Zero();
};

inline constexpr double kNsPerS = 1e9;
inline constexpr double ns_to_s(std::int64_t t_ns) { return static_cast<double>(t_ns) / kNsPerS; }

// Timestamps the pipeline accepts: within ±2^62 ns (±146 years around the clock's origin), so the
// difference of any two fits an int64. The formats layer refuses samples beyond it.
inline constexpr std::int64_t kMaxAbsTimestampNs = std::int64_t{1} << 62;
inline constexpr bool is_valid_timestamp(std::int64_t t_ns) {
  return t_ns >= -kMaxAbsTimestampNs && t_ns <= kMaxAbsTimestampNs;
}

// a − b and a + b clamped to the int64 range. Timestamps come from clients, and two of them can
// lie further apart than an int64 holds (-6e18 and +6e18 ns are both valid).
inline std::int64_t saturating_sub(std::int64_t a, std::int64_t b) {
  std::int64_t result = 0;
  if (__builtin_sub_overflow(a, b, &result)) return b < 0 ? INT64_MAX : INT64_MIN;
  return result;
}
inline std::int64_t saturating_add(std::int64_t a, std::int64_t b) {
  std::int64_t result = 0;
  if (__builtin_add_overflow(a, b, &result)) return b > 0 ? INT64_MAX : INT64_MIN;
  return result;
}

}  // namespace pedonav::core
