#include "formats/sensorlogger_push.h"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <optional>

#include "formats/field_error.h"
#include "formats/sensorlogger_conventions.h"
#include "formats/utf8.h"

namespace pedonav::formats {
namespace {

using nlohmann::json;

struct Reading {
  std::int64_t t_ns = 0;
  Eigen::Vector3d value = Eigen::Vector3d::Zero();
};

std::int64_t reading_time_ns(const json& reading, const std::string& pointer) {
  const auto time = reading.find("time");
  if (time != reading.end() && time->is_number_integer()) {
    const std::int64_t t_ns = time->get<std::int64_t>();
    if (!core::is_valid_timestamp(t_ns)) {
      throw FieldError(pointer + "/time", "beyond ±2^62 ns (146 years from 1970)");
    }
    return t_ns;
  }
  // A double holds epoch nanoseconds to ~0.1 µs; llround is defined only within int64's range.
  constexpr double kLimit = 4.6e18;  // within ±2^62, as integer times are
  if (time != reading.end() && time->is_number() && std::abs(time->get<double>()) < kLimit) {
    return std::llround(time->get<double>());
  }
  throw FieldError(pointer + "/time", "required; expected epoch nanoseconds (an integer)");
}

// values.{keys}, or nullopt when one of them is absent or not a number (the reading is then of a
// kind this does not use: a magnetometer reading with only magneticBearing).
template <std::size_t N>
std::optional<std::array<double, N>> numbers(const json& reading, const char* const (&keys)[N]) {
  const auto values = reading.find("values");
  if (values == reading.end() || !values->is_object()) return std::nullopt;
  std::array<double, N> out{};
  for (std::size_t i = 0; i < N; ++i) {
    const auto value = values->find(keys[i]);
    if (value == values->end() || !value->is_number()) return std::nullopt;
    out[i] = value->template get<double>();
  }
  return out;
}

void sort_by_time(std::vector<Reading>& readings) {
  std::stable_sort(readings.begin(), readings.end(),
                   [](const Reading& a, const Reading& b) { return a.t_ns < b.t_ns; });
}

// Gravity at t_ns, linear between the readings around it (readings non-empty, in time order).
Eigen::Vector3d gravity_at(const std::vector<Reading>& gravity, std::int64_t t_ns) {
  const auto after = std::lower_bound(gravity.begin(), gravity.end(), t_ns,
                                      [](const Reading& r, std::int64_t t) { return r.t_ns < t; });
  if (after == gravity.begin()) return gravity.front().value;
  if (after == gravity.end()) return gravity.back().value;
  const Reading& b = *after;
  const Reading& a = *(after - 1);
  if (b.t_ns == a.t_ns) return b.value;
  const double f = static_cast<double>(t_ns - a.t_ns) / static_cast<double>(b.t_ns - a.t_ns);
  return a.value + f * (b.value - a.value);
}

double median_norm(const std::vector<Reading>& readings) {
  std::vector<double> norms;
  for (const Reading& r : readings) norms.push_back(r.value.norm());
  const auto middle = norms.begin() + static_cast<std::ptrdiff_t>(norms.size() / 2);
  std::nth_element(norms.begin(), middle, norms.end());
  return *middle;
}

// +1 for Android's signs, −1 for iOS's: the acceleration with gravity points up at rest, so its
// mean cosine with up (from the OS's attitude at the nearest time) is positive on Android.
double detect_sign(const std::vector<Reading>& total, const std::vector<Reading>& up,
                   std::vector<std::string>& notes) {
  if (up.empty() || total.empty()) {
    notes.push_back(
        "no orientation readings: Android signs assumed (push ?platform=ios if the "
        "phone is an iPhone without \"Standardise Units & Frames\")");
    return 1.0;
  }
  double sum_cos = 0.0;
  for (const Reading& sample : total) {
    const auto nearest =
        std::lower_bound(up.begin(), up.end(), sample.t_ns,
                         [](const Reading& r, std::int64_t t) { return r.t_ns < t; });
    const Reading& u = nearest == up.end() ? up.back() : *nearest;
    const double norm = sample.value.norm();
    if (norm > 0.0) sum_cos += sample.value.dot(u.value) / norm;
  }
  const bool ios = sum_cos < 0.0;
  notes.push_back(ios ? "iOS sign convention detected from orientation: accelerometer negated"
                      : "Android sign convention detected from orientation");
  return ios ? -1.0 : 1.0;
}

}  // namespace

SensorLoggerMessage parse_sensorlogger_message(std::string_view body, PushPlatform platform) {
  json document;
  try {
    document = json::parse(body);
  } catch (const json::exception& error) {  // not JSON, or a number beyond a double (406)
    throw FieldError("", malformed_json_text(error), FieldError::Kind::kMalformed);
  }
  if (!document.is_object()) throw FieldError("", "expected a Sensor Logger message (an object)");
  SensorLoggerMessage message;
  const auto id = document.find("messageId");
  if (id == document.end() || !id->is_number_integer() || id->get<std::int64_t>() < 0) {
    throw FieldError("/messageId", "required; expected a non-negative integer");
  }
  message.message_id = id->get<std::int64_t>();
  for (const auto& [key, field] :
       {std::pair{"sessionId", &message.session_id}, std::pair{"deviceId", &message.device_id}}) {
    const auto value = document.find(key);
    if (value == document.end() || !value->is_string() || value->get<std::string>().empty()) {
      throw FieldError(std::string("/") + key, "required; expected a non-empty string");
    }
    *field = value->get<std::string>();
  }
  const auto payload = document.find("payload");
  if (payload == document.end() || !payload->is_array()) {
    throw FieldError("/payload", "required; expected a list of readings");
  }
  const auto is_test = [](const json& reading) {
    if (!reading.is_object()) return false;
    const auto name = reading.find("name");
    return name != reading.end() && name->is_string() && name->get<std::string>() == "test";
  };
  if (!payload->empty() && is_test((*payload)[0])) {
    message.test = true;
    return message;
  }

  std::vector<Reading> accelerometer, gravity, total, gyroscope, up;
  for (std::size_t i = 0; i < payload->size(); ++i) {
    const json& reading = (*payload)[i];
    const std::string pointer = "/payload/" + std::to_string(i);
    if (!reading.is_object() || !reading.contains("name") || !reading["name"].is_string()) {
      throw FieldError(pointer, "expected a reading {name, time, values}");
    }
    const std::string name = reading["name"].get<std::string>();
    std::vector<Reading>* target = name == "accelerometer"       ? &accelerometer
                                   : name == "gravity"           ? &gravity
                                   : name == "totalacceleration" ? &total
                                   : name == "gyroscope"         ? &gyroscope
                                                                 : nullptr;
    if (target) {
      if (const auto xyz = numbers(reading, {"x", "y", "z"})) {
        target->push_back({reading_time_ns(reading, pointer), {(*xyz)[0], (*xyz)[1], (*xyz)[2]}});
      }
    } else if (name == "orientation") {
      if (const auto q = numbers(reading, {"qw", "qx", "qy", "qz"})) {
        up.push_back(
            {reading_time_ns(reading, pointer), up_in_body((*q)[0], (*q)[1], (*q)[2], (*q)[3])});
      }
    }
  }
  for (std::vector<Reading>* readings : {&accelerometer, &gravity, &total, &gyroscope, &up}) {
    sort_by_time(*readings);
  }

  if (total.empty() && !accelerometer.empty()) {
    if (gravity.empty()) {
      throw FieldError("/payload",
                       "accelerometer readings come without gravity (Sensor Logger's accelerometer "
                       "has gravity removed): turn on Gravity in the app's sensors");
    }
    const std::optional<double> scale = sensorlogger_unit_scale(median_norm(gravity));
    if (scale && *scale != 1.0) message.notes.push_back("units: g, converted to m/s²");
    for (const Reading& a : accelerometer) {
      total.push_back({a.t_ns, (a.value + gravity_at(gravity, a.t_ns)) * scale.value_or(1.0)});
    }
  } else if (!total.empty()) {
    message.notes.push_back("totalacceleration (Android, with gravity) used as the accelerometer");
  }
  double sign = 1.0;
  if (platform == PushPlatform::kIos) {
    sign = -1.0;
    message.notes.push_back("iOS signs (?platform=ios): accelerometer negated");
  } else if (platform == PushPlatform::kAndroid) {
    message.notes.push_back("Android signs (?platform=android)");
  } else if (!accelerometer.empty()) {
    sign = detect_sign(total, up, message.notes);
  }
  for (const Reading& a : total) {
    message.samples.push_back({a.t_ns, core::Sensor::kAccelerometer, sign * a.value});
  }
  for (const Reading& g : gyroscope) {
    message.samples.push_back({g.t_ns, core::Sensor::kGyroscope, g.value});
  }
  for (const core::Sample& sample : message.samples) {
    if (!sample.value.allFinite()) {  // two readings near 1e308 added, or scaled from g
      throw FieldError("/payload", "a reading's values overflow when converted to m/s²");
    }
  }
  return message;
}

}  // namespace pedonav::formats
