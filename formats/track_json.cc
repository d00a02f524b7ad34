#include "formats/track_json.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <type_traits>

#include "formats/utf8.h"

namespace pedonav::formats {
namespace {

void append_number(std::string& out, double value) {
  if (!std::isfinite(value)) {
    out += "null";
    return;
  }
  char text[32];
  const auto [end, error] = std::to_chars(text, text + sizeof text, value);
  out.append(text, error == std::errc() ? end : text);
}

template <typename Integer>
requires std::is_integral_v<Integer>
void append_number(std::string& out, Integer value) {
  char text[24];
  const auto [end, error] = std::to_chars(text, text + sizeof text, value);
  out.append(text, error == std::errc() ? end : text);
}

// {"x":…,"y":…} or {"x":…,"y":…,"z":…}: every position and velocity of the API has this shape.
void append_xy(std::string& out, double x, double y) {
  out += R"({"x":)";
  append_number(out, x);
  out += R"(,"y":)";
  append_number(out, y);
}

void append_vector(std::string& out, const Eigen::Vector2d& v) {
  append_xy(out, v.x(), v.y());
  out += '}';
}

void append_vector(std::string& out, const Eigen::Vector3d& v) {
  append_xy(out, v.x(), v.y());
  out += R"(,"z":)";
  append_number(out, v.z());
  out += '}';
}

}  // namespace

std::string track_page_json(const std::string& session_id, std::int64_t next_since_t_ns, bool more,
                            const std::vector<core::TrackPoint>& points) {
  constexpr std::size_t kBytesPerPoint = 300;
  std::string out;
  out.reserve(128 + kBytesPerPoint * points.size());
  out += more ? R"({"more":true,"next_since_t_ns":)" : R"({"more":false,"next_since_t_ns":)";
  append_number(out, next_since_t_ns);
  out += R"(,"points":[)";
  for (std::size_t i = 0; i < points.size(); ++i) {
    const core::TrackPoint& point = points[i];
    out += i == 0 ? R"({"accel_magnitude_mps2":)" : R"(,{"accel_magnitude_mps2":)";
    append_number(out, point.accel_magnitude_mps2);
    out += R"(,"heading_rad":)";
    append_number(out, point.heading_rad);
    out += R"(,"ins_position_m":)";
    append_vector(out, point.ins_position_m);
    out += R"(,"ins_velocity_mps":)";
    append_vector(out, point.ins_velocity_mps);
    out += R"(,"position_m":)";
    append_vector(out, point.position_m);
    out += R"(,"t_ns":)";
    append_number(out, point.t_ns);
    out += '}';
  }
  out += R"(],"session_id":)";
  out += to_json_text(session_id);  // the id as a JSON string, escaped by the library
  out += '}';
  return out;
}

void TrajectoryPointsText::extend(const std::vector<core::Step>& steps) {
  for (std::size_t i = size(); i < steps.size(); ++i) {
    const core::Step& step = steps[i];
    const std::size_t start = text_.size();
    try {
      text_ += R"({"heading_rad":)";
      append_number(text_, step.heading_rad);
      text_ += R"(,"index":)";
      append_number(text_, step.index);
      text_ += R"(,"position_m":)";
      append_vector(text_, step.position_m);
      text_ += R"(,"t_ns":)";
      append_number(text_, step.t_ns);
      text_ += "},";
      starts_.push_back(start);
    } catch (...) {
      text_.resize(start);  // out of memory: no half-written point
      throw;
    }
  }
}

void TrajectoryPointsText::clear() {
  text_.clear();
  starts_.clear();
}

std::string_view TrajectoryPointsText::range(std::size_t first, std::size_t count) const {
  if (count == 0) return {};
  const std::size_t end = first + count == size() ? text_.size() : starts_[first + count];
  return std::string_view(text_).substr(starts_[first], end - starts_[first] - 1);  // no last ','
}

std::string trajectory_page_json(const std::string& session_id, std::uint64_t since,
                                 std::uint64_t next_since, bool more, std::string_view points) {
  std::string out;
  out.reserve(160 + session_id.size() + points.size());
  out += R"({"frame":"local","more":)";
  out += more ? "true" : "false";
  out += R"(,"next_since":)";
  append_number(out, next_since);
  out += R"(,"origin_m":{"x":0.0,"y":0.0},"points":[)";
  out += points;
  out += R"(],"session_id":)";
  out += to_json_text(session_id);
  out += R"(,"since":)";
  append_number(out, since);
  out += '}';
  return out;
}

std::string trajectory_page_json(const std::string& session_id, std::uint64_t since,
                                 std::uint64_t next_since, bool more,
                                 const std::vector<core::Step>& steps) {
  TrajectoryPointsText points;
  points.extend(steps);
  return trajectory_page_json(session_id, since, next_since, more, points.range(0, points.size()));
}

}  // namespace pedonav::formats
