#include "storage/track_chunk.h"

#include <array>
#include <bit>
#include <cstdint>

namespace pedonav::storage {
namespace {

constexpr std::size_t kValues = kTrackPointBytes / 8;

void put_u64(std::string& out, std::uint64_t value) {
  std::array<char, 8> bytes;
  for (std::size_t i = 0; i < 8; ++i) bytes[i] = static_cast<char>((value >> (8 * i)) & 0xffu);
  out.append(bytes.data(), bytes.size());
}

std::uint64_t get_u64(const char* bytes) {
  std::uint64_t value = 0;
  for (std::size_t i = 0; i < 8; ++i) {
    value |= static_cast<std::uint64_t>(static_cast<unsigned char>(bytes[i])) << (8 * i);
  }
  return value;
}

}  // namespace

std::string pack_track_points(std::span<const core::TrackPoint> points) {
  std::string chunk;
  chunk.reserve(points.size() * kTrackPointBytes);
  for (const core::TrackPoint& point : points) {
    put_u64(chunk, static_cast<std::uint64_t>(point.t_ns));
    const std::array<double, kValues - 1> values = {
        point.heading_rad,          point.position_m.x(),       point.position_m.y(),
        point.ins_position_m.x(),   point.ins_position_m.y(),   point.ins_position_m.z(),
        point.ins_velocity_mps.x(), point.ins_velocity_mps.y(), point.ins_velocity_mps.z(),
        point.accel_magnitude_mps2};
    for (const double value : values) put_u64(chunk, std::bit_cast<std::uint64_t>(value));
  }
  return chunk;
}

bool unpack_track_points(std::string_view chunk, std::int64_t after_t_ns, std::size_t limit,
                         std::vector<core::TrackPoint>& out) {
  if (chunk.size() % kTrackPointBytes != 0) return false;
  for (std::size_t at = 0; at < chunk.size() && out.size() < limit; at += kTrackPointBytes) {
    const char* bytes = chunk.data() + at;
    const auto t_ns = static_cast<std::int64_t>(get_u64(bytes));
    if (t_ns <= after_t_ns) continue;
    std::array<double, kValues - 1> v;
    for (std::size_t i = 0; i < v.size(); ++i) {
      v[i] = std::bit_cast<double>(get_u64(bytes + 8 * (i + 1)));
    }
    out.push_back({.t_ns = t_ns,
                   .heading_rad = v[0],
                   .position_m = {v[1], v[2]},
                   .ins_position_m = {v[3], v[4], v[5]},
                   .ins_velocity_mps = {v[6], v[7], v[8]},
                   .accel_magnitude_mps2 = v[9]});
  }
  return true;
}

}  // namespace pedonav::storage
