#pragma once

// A simulated walk as Sensor Logger records it: the readings of its HTTP push (iOS shape:
// accelerometer without gravity + gravity + orientation, signs opposite to Android's; Android
// shape: totalacceleration) and the same readings as the app's CSV export folder.
#include <Eigen/Geometry>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/simulator.h"

namespace pedonav::formats::testing {

inline constexpr std::int64_t kSensorLoggerEpochNs = 1'716'760'513'715'797'500;  // above 2^53

struct SensorLoggerReading {
  std::string name;
  std::int64_t time = 0;
  std::vector<std::pair<std::string, double>> values;
  nlohmann::json to_json() const {
    nlohmann::json v = nlohmann::json::object();
    for (const auto& [key, value] : values) v[key] = value;
    return {{"name", name}, {"time", time}, {"values", v}};
  }
};

inline std::vector<SensorLoggerReading> sensorlogger_readings(const core::SimulatedWalk& walk,
                                                              bool ios) {
  std::vector<SensorLoggerReading> readings;
  Eigen::Vector3d gravity = walk.accelerometer.front().value;
  for (const core::Sample& s : walk.accelerometer) {
    const std::int64_t t = kSensorLoggerEpochNs + s.t_ns;
    gravity += 0.02 * (s.value - gravity);  // the OS's gravity estimate: a slow low-pass
    const double sign = ios ? -1.0 : 1.0;
    const Eigen::Vector3d linear = sign * (s.value - gravity);
    const Eigen::Vector3d down = sign * gravity;
    readings.push_back(
        {"accelerometer", t, {{"x", linear.x()}, {"y", linear.y()}, {"z", linear.z()}}});
    readings.push_back({"gravity", t, {{"x", down.x()}, {"y", down.y()}, {"z", down.z()}}});
    if (!ios) {  // Android alone sends the acceleration with gravity, as measured
      readings.push_back(
          {"totalacceleration", t, {{"x", s.value.x()}, {"y", s.value.y()}, {"z", s.value.z()}}});
      continue;
    }
    const Eigen::Quaterniond world_from_body =
        Eigen::Quaterniond::FromTwoVectors(gravity.normalized(), Eigen::Vector3d::UnitZ());
    readings.push_back({"orientation",
                        t,
                        {{"qw", world_from_body.w()},
                         {"qx", world_from_body.x()},
                         {"qy", world_from_body.y()},
                         {"qz", world_from_body.z()}}});
  }
  for (const core::Sample& s : walk.gyroscope) {
    readings.push_back({"gyroscope",
                        kSensorLoggerEpochNs + s.t_ns,
                        {{"x", s.value.x()}, {"y", s.value.y()}, {"z", s.value.z()}}});
  }
  std::stable_sort(readings.begin(), readings.end(),
                   [](const auto& a, const auto& b) { return a.time < b.time; });
  return readings;
}

// The readings in messages of about `period_s` each, messageId from 0.
inline std::vector<nlohmann::json> sensorlogger_messages(
    const std::vector<SensorLoggerReading>& readings, double period_s,
    const std::string& session_id = "6f1c1c5e-0e4e-4a55-9d2f-3b1f0b6f2a11") {
  std::vector<nlohmann::json> messages;
  const auto period_ns = static_cast<std::int64_t>(period_s * 1e9);
  for (const SensorLoggerReading& reading : readings) {
    const std::int64_t slot = (reading.time - kSensorLoggerEpochNs) / period_ns;
    while (static_cast<std::int64_t>(messages.size()) <= slot) {
      messages.push_back({{"messageId", messages.size()},
                          {"sessionId", session_id},
                          {"deviceId", "2b8e7a3c-1d4f-4e6a-9c0b-7f5e3d2a1b09"},
                          {"payload", nlohmann::json::array()}});
    }
    messages[static_cast<std::size_t>(slot)]["payload"].push_back(reading.to_json());
  }
  return messages;
}

// The same readings as the app's CSV export folder (columns in its z, y, x order).
inline void write_sensorlogger_export(const std::vector<SensorLoggerReading>& readings,
                                      const std::filesystem::path& dir, bool ios) {
  std::filesystem::create_directories(dir);
  const std::vector<std::pair<std::string, std::string>> files = {
      {"accelerometer", "Accelerometer.csv"},
      {"gravity", "Gravity.csv"},
      {"totalacceleration", "TotalAcceleration.csv"},
      {"gyroscope", "Gyroscope.csv"},
      {"orientation", "Orientation.csv"}};
  for (const auto& [name, file] : files) {
    std::ofstream out;
    char line[256];
    for (const SensorLoggerReading& r : readings) {
      if (r.name != name) continue;
      if (!out.is_open()) {
        out.open(dir / file);
        out << (name == "orientation" ? "time,seconds_elapsed,qz,qy,qx,qw\n"
                                      : "time,seconds_elapsed,z,y,x\n");
      }
      const double elapsed = static_cast<double>(r.time - kSensorLoggerEpochNs) / 1e9;
      if (name == "orientation") {
        std::snprintf(line, sizeof line, "%lld,%.9f,%.17g,%.17g,%.17g,%.17g\n",
                      static_cast<long long>(r.time), elapsed, r.values[3].second,
                      r.values[2].second, r.values[1].second, r.values[0].second);
      } else {
        std::snprintf(line, sizeof line, "%lld,%.9f,%.17g,%.17g,%.17g\n",
                      static_cast<long long>(r.time), elapsed, r.values[2].second,
                      r.values[1].second, r.values[0].second);
      }
      out << line;
    }
  }
  std::ofstream(dir / "Metadata.csv")
      << "version,device name,recording time,platform\n2," << (ios ? "iPhone" : "Pixel")
      << ",2024-05-26_21-55-13," << (ios ? "ios" : "android") << "\n";
}

}  // namespace pedonav::formats::testing
