#include "formats/summary_json.h"

#include <limits>
#include <numbers>

namespace pedonav::formats {
namespace {

double to_deg(double rad) { return rad * 180.0 / std::numbers::pi; }

nlohmann::json xyz(const Eigen::Vector3d& v) { return {{"x", v.x()}, {"y", v.y()}, {"z", v.z()}}; }

nlohmann::json stream_to_json(const core::StreamStats& stream) {
  return {{"samples", stream.samples},
          {"first_t_ns", stream.first_t_ns},
          {"last_t_ns", stream.last_t_ns},
          {"rate_hz", stream.mean_rate_hz()}};
}

// A number as summary_to_json wrote it: NaN and ±∞ were written as null.
double number(const nlohmann::json& json, const char* key) {
  const nlohmann::json& value = json.at(key);
  return value.is_null() ? std::numeric_limits<double>::quiet_NaN() : value.get<double>();
}

Eigen::Vector3d xyz_from_json(const nlohmann::json& json) {
  return {number(json, "x"), number(json, "y"), number(json, "z")};
}

}  // namespace

nlohmann::json summary_to_json(const core::PipelineSummary& summary) {
  nlohmann::json heading = nullptr;
  if (summary.heading_available) {
    const core::HeadingStats& stats = summary.step_heading;
    heading = {{"final_rad", summary.heading_rad},   {"final_deg", to_deg(summary.heading_rad)},
               {"steps_first_rad", stats.first_rad}, {"steps_last_rad", stats.last_rad},
               {"steps_mean_rad", stats.mean_rad},   {"steps_mean_deg", to_deg(stats.mean_rad)},
               {"steps_min_rad", stats.min_rad},     {"steps_max_rad", stats.max_rad}};
  }
  nlohmann::json streams = nlohmann::json::object();
  for (int i = 0; i < core::kSensorCount; ++i) {
    const auto sensor = static_cast<core::Sensor>(i);
    const core::StreamStats& stream = summary.streams[static_cast<std::size_t>(i)];
    if (stream.samples > 0)
      streams[std::string(core::sensor_name(sensor))] = stream_to_json(stream);
  }
  return {{"steps", summary.steps},
          {"distance_m", summary.distance_m},
          {"position_m", xyz(summary.position_m)},
          {"duration_s", summary.duration_s},
          {"first_t_ns", summary.first_t_ns},
          {"last_t_ns", summary.last_t_ns},
          {"heading", heading},
          {"ins",
           {{"position_m", xyz(summary.ins.position_m)},
            {"velocity_mps", xyz(summary.ins.velocity_mps)},
            {"distance_from_start_m", summary.ins.position_m.norm()}}},
          {"streams", streams},
          {"late_samples", summary.late_samples},
          {"gaps", summary.gaps}};
}

core::PipelineSummary summary_from_json(const nlohmann::json& json) {
  core::PipelineSummary summary;
  summary.steps = json.value("steps", std::uint64_t{0});
  summary.distance_m = json.contains("distance_m") ? number(json, "distance_m") : 0.0;
  if (json.contains("position_m")) summary.position_m = xyz_from_json(json["position_m"]);
  summary.duration_s = json.contains("duration_s") ? number(json, "duration_s") : 0.0;
  summary.first_t_ns = json.value("first_t_ns", std::int64_t{0});
  summary.last_t_ns = json.value("last_t_ns", std::int64_t{0});
  if (const auto heading = json.find("heading"); heading != json.end() && heading->is_object()) {
    summary.heading_available = true;
    summary.heading_rad = number(*heading, "final_rad");
    core::HeadingStats& stats = summary.step_heading;
    stats.first_rad = number(*heading, "steps_first_rad");
    stats.last_rad = number(*heading, "steps_last_rad");
    stats.mean_rad = number(*heading, "steps_mean_rad");
    stats.min_rad = number(*heading, "steps_min_rad");
    stats.max_rad = number(*heading, "steps_max_rad");
  }
  if (const auto ins = json.find("ins"); ins != json.end()) {
    summary.ins.position_m = xyz_from_json(ins->at("position_m"));
    summary.ins.velocity_mps = xyz_from_json(ins->at("velocity_mps"));
  }
  if (const auto streams = json.find("streams"); streams != json.end()) {
    for (int i = 0; i < core::kSensorCount; ++i) {
      const auto stream =
          streams->find(std::string(core::sensor_name(static_cast<core::Sensor>(i))));
      if (stream == streams->end()) continue;
      core::StreamStats& stats = summary.streams[static_cast<std::size_t>(i)];
      stats.samples = stream->at("samples").get<std::uint64_t>();
      stats.first_t_ns = stream->at("first_t_ns").get<std::int64_t>();
      stats.last_t_ns = stream->at("last_t_ns").get<std::int64_t>();
    }
  }
  summary.late_samples = json.value("late_samples", std::uint64_t{0});
  summary.gaps = json.value("gaps", std::uint64_t{0});
  return summary;
}

nlohmann::json step_to_json(const core::Step& step) {
  return {{"index", step.index},
          {"t_ns", step.t_ns},
          {"length_m", step.length_m},
          {"heading_rad", step.heading_rad},
          {"position_m", {{"x", step.position_m.x()}, {"y", step.position_m.y()}}}};
}

nlohmann::json truth_to_json(const core::WalkScenario& scenario, const core::WalkTruth& truth) {
  return {
      {"scenario", scenario.name},
      {"seed", scenario.seed},
      {"steps", truth.steps},
      {"distance_m", truth.distance_m},
      {"final_position_m", {{"x", truth.final_position_m.x()}, {"y", truth.final_position_m.y()}}},
      {"final_heading_rad", truth.final_heading_rad},
      {"duration_s", truth.duration_s},
      {"step_t_ns", truth.step_t_ns},
      {"phone_pitch_rad", scenario.phone_pitch_rad},
      {"accel_rate_hz", scenario.accel_rate_hz},
      {"gyro_rate_hz", scenario.gyro_rate_hz}};
}

}  // namespace pedonav::formats
