#include "service/session_result_json.h"

#include <cstdint>
#include <numbers>

#include "formats/json_members.h"
#include "formats/summary_json.h"

namespace pedonav::service {
namespace {

// As formats::summary_to_json converts, to the same bits.
double to_deg(double rad) { return rad * 180.0 / std::numbers::pi; }

void append_xyz(std::string& out, const Eigen::Vector3d& v) {
  formats::JsonMembers members(out);
  members.number("x", v.x());
  members.number("y", v.y());
  members.number("z", v.z());
}

void append_heading(std::string& out, const core::PipelineSummary& summary) {
  if (!summary.heading_available) {
    out += "null";
    return;
  }
  const core::HeadingStats& stats = summary.step_heading;
  formats::JsonMembers members(out);
  members.number("final_deg", to_deg(summary.heading_rad));
  members.number("final_rad", summary.heading_rad);
  members.number("steps_first_rad", stats.first_rad);
  members.number("steps_last_rad", stats.last_rad);
  members.number("steps_max_rad", stats.max_rad);
  members.number("steps_mean_deg", to_deg(stats.mean_rad));
  members.number("steps_mean_rad", stats.mean_rad);
  members.number("steps_min_rad", stats.min_rad);
}

void append_ins(std::string& out, const core::InertialNavigator::State& ins) {
  formats::JsonMembers members(out);
  members.number("distance_from_start_m", ins.position_m.norm());
  append_xyz(members.key("position_m"), ins.position_m);
  append_xyz(members.key("velocity_mps"), ins.velocity_mps);
}

// The streams with samples, by name; the enum's order is the names' order.
static_assert(core::sensor_name(core::Sensor::kAccelerometer) <
                  core::sensor_name(core::Sensor::kGyroscope) &&
              core::sensor_name(core::Sensor::kGyroscope) <
                  core::sensor_name(core::Sensor::kMagnetometer) &&
              core::kSensorCount == 3);
void append_streams(std::string& out, const core::PipelineSummary& summary) {
  formats::JsonMembers members(out);
  for (int i = 0; i < core::kSensorCount; ++i) {
    const core::StreamStats& stream = summary.streams[static_cast<std::size_t>(i)];
    if (stream.samples == 0) continue;
    formats::JsonMembers fields(members.key(core::sensor_name(static_cast<core::Sensor>(i))));
    fields.number("first_t_ns", stream.first_t_ns);
    fields.number("last_t_ns", stream.last_t_ns);
    fields.number("rate_hz", stream.mean_rate_hz());
    fields.number("samples", stream.samples);
  }
}

}  // namespace

std::string result_json_text(const SessionResult& result) {
  constexpr std::size_t kTypicalBytes = 1100;  // a walk with both streams, no warnings
  const core::PipelineSummary& engine = result.engine;
  return formats::json_object_text(kTypicalBytes, [&](formats::JsonMembers& members) {
    members.number("distance_m", engine.distance_m);
    members.number("duration_s", engine.duration_s);
    members.number("first_t_ns", engine.first_t_ns);
    members.number("gaps", engine.gaps);
    append_heading(members.key("heading"), engine);
    append_ins(members.key("ins"), engine.ins);
    members.number("last_t_ns", engine.last_t_ns);
    members.number("late_samples", engine.late_samples);
    members.number("missing_count", result.missing_count);
    formats::append_json_numbers<std::int64_t>(members.key("missing_seqs"), result.missing_seqs);
    append_xyz(members.key("position_m"), engine.position_m);
    members.key("status") += result.ended ? "\"ended\"" : "\"active\"";
    members.number("steps", engine.steps);
    append_streams(members.key("streams"), engine);
    // Rare, and free text: nlohmann escapes them.
    members.key("warnings") += nlohmann::json(result.warnings).dump();
  });
}

nlohmann::json result_to_json(const SessionResult& result) {
  nlohmann::json json = formats::summary_to_json(result.engine);
  json["status"] = result.ended ? "ended" : "active";
  json["missing_seqs"] = result.missing_seqs;
  json["missing_count"] = result.missing_count;
  json["warnings"] = result.warnings;
  return json;
}

SessionResult result_from_json(const nlohmann::json& json) {
  SessionResult result;
  result.engine = formats::summary_from_json(json);
  result.ended = json.value("status", "") == "ended";
  result.missing_seqs = json.value("missing_seqs", std::vector<std::int64_t>{});
  result.missing_count = json.value("missing_count", std::int64_t{0});
  result.warnings = json.value("warnings", std::vector<std::string>{});
  return result;
}

}  // namespace pedonav::service
