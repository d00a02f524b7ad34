#pragma once

#include <cstddef>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "core/pipeline.h"

namespace pedonav::storage {

// Track points packed into one BLOB, stored as one row per accepted batch instead of one row per
// point (storage/sqlite_schema.cc, version 4). Each point is kTrackPointBytes: t_ns as a signed
// 64-bit integer, then heading_rad, position_m (x, y), ins_position_m (x, y, z), ins_velocity_mps
// (x, y, z) and accel_magnitude_mps2 as IEEE-754 doubles, all little-endian, so every value (NaN,
// ±∞, −0) comes back bit for bit on any host.
inline constexpr std::size_t kTrackPointBytes = 11 * 8;

std::string pack_track_points(std::span<const core::TrackPoint> points);

// Appends the points of `chunk` with t_ns > after_t_ns to `out`, oldest first, until `out` holds
// `limit`; returns false, appending nothing, when the chunk is not a whole number of points.
bool unpack_track_points(std::string_view chunk, std::int64_t after_t_ns, std::size_t limit,
                         std::vector<core::TrackPoint>& out);

}  // namespace pedonav::storage
