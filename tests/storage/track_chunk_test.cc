#include "storage/track_chunk.h"

#include <gtest/gtest.h>

#include <bit>
#include <cstdint>
#include <limits>
#include <vector>

namespace pedonav::storage {
namespace {

core::TrackPoint point_at(std::int64_t t_ns, double value) {
  return {.t_ns = t_ns,
          .heading_rad = value,
          .position_m = {value + 1, value + 2},
          .ins_position_m = {value + 3, value + 4, value + 5},
          .ins_velocity_mps = {value + 6, value + 7, value + 8},
          .accel_magnitude_mps2 = value + 9};
}

std::uint64_t bits(double value) { return std::bit_cast<std::uint64_t>(value); }

TEST(TrackChunkTest, EveryValueComesBackBitForBit) {
  core::TrackPoint odd = point_at(std::numeric_limits<std::int64_t>::min(), 0.0);
  odd.heading_rad = -0.0;
  odd.position_m = {std::numeric_limits<double>::infinity(),
                    -std::numeric_limits<double>::infinity()};
  odd.ins_position_m.x() = std::bit_cast<double>(std::uint64_t{0x7ff8'0000'dead'beefu});  // a NaN
  odd.ins_velocity_mps.y() = std::numeric_limits<double>::denorm_min();
  const std::vector<core::TrackPoint> points = {odd, point_at(5, 0.1), point_at(6, -1e300)};

  const std::string chunk = pack_track_points(points);
  EXPECT_EQ(chunk.size(), 3 * kTrackPointBytes);
  EXPECT_EQ(static_cast<unsigned char>(chunk[kTrackPointBytes]), 5u);  // t_ns little-endian
  std::vector<core::TrackPoint> back;
  ASSERT_TRUE(unpack_track_points(chunk, std::numeric_limits<std::int64_t>::min(), 10, back));
  // INT64_MIN is not after itself: the first point is skipped unless asked for from before it.
  ASSERT_EQ(back.size(), 2u);
  back.clear();
  core::TrackPoint copy = odd;
  copy.t_ns += 1;
  ASSERT_TRUE(unpack_track_points(pack_track_points(std::vector{copy}),
                                  std::numeric_limits<std::int64_t>::min(), 10, back));
  ASSERT_EQ(back.size(), 1u);
  EXPECT_EQ(back[0].t_ns, copy.t_ns);
  EXPECT_EQ(bits(back[0].heading_rad), bits(-0.0));
  EXPECT_EQ(back[0].position_m.x(), std::numeric_limits<double>::infinity());
  EXPECT_EQ(back[0].position_m.y(), -std::numeric_limits<double>::infinity());
  EXPECT_EQ(bits(back[0].ins_position_m.x()), 0x7ff8'0000'dead'beefu);
  EXPECT_EQ(back[0].ins_velocity_mps.y(), std::numeric_limits<double>::denorm_min());

  back.clear();
  ASSERT_TRUE(unpack_track_points(chunk, 5, 10, back));
  ASSERT_EQ(back.size(), 1u);
  EXPECT_EQ(back[0].t_ns, 6);
  EXPECT_EQ(back[0].heading_rad, -1e300);
  EXPECT_EQ(back[0].ins_position_m.z(), -1e300 + 5);
  EXPECT_EQ(back[0].accel_magnitude_mps2, -1e300 + 9);
}

TEST(TrackChunkTest, UnpackingStopsAtTheLimitAndAppends) {
  const std::string chunk =
      pack_track_points(std::vector{point_at(1, 0), point_at(2, 0), point_at(3, 0)});
  std::vector<core::TrackPoint> out = {point_at(0, 0)};
  ASSERT_TRUE(unpack_track_points(chunk, 0, 3, out));
  ASSERT_EQ(out.size(), 3u);
  EXPECT_EQ(out[1].t_ns, 1);
  EXPECT_EQ(out[2].t_ns, 2);
}

TEST(TrackChunkTest, AChunkOfPartPointsIsRefusedWithNothingAppended) {
  std::string chunk = pack_track_points(std::vector{point_at(1, 0), point_at(2, 0)});
  chunk.pop_back();
  std::vector<core::TrackPoint> out;
  EXPECT_FALSE(unpack_track_points(chunk, 0, 10, out));
  EXPECT_TRUE(out.empty());
  EXPECT_TRUE(unpack_track_points("", 0, 10, out));
  EXPECT_TRUE(out.empty());
}

}  // namespace
}  // namespace pedonav::storage
