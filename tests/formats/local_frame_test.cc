#include "formats/local_frame.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>

namespace pedonav::formats {
namespace {

constexpr double kRadPerDeg = std::numbers::pi / 180.0;

// Independent construction: WGS84 geodetic to Earth-centred coordinates, then the exact rotation
// into east/north/up at the origin.
Eigen::Vector3d ecef_m(double latitude_deg, double longitude_deg) {
  constexpr double a = 6378137.0;
  constexpr double f = 1.0 / 298.257223563;
  constexpr double e2 = f * (2.0 - f);
  const double lat = latitude_deg * kRadPerDeg;
  const double lon = longitude_deg * kRadPerDeg;
  const double n = a / std::sqrt(1.0 - e2 * std::sin(lat) * std::sin(lat));
  return {n * std::cos(lat) * std::cos(lon), n * std::cos(lat) * std::sin(lon),
          n * (1.0 - e2) * std::sin(lat)};
}

Eigen::Vector2d exact_east_north_m(double lat0, double lon0, double lat, double lon) {
  const Eigen::Vector3d d = ecef_m(lat, lon) - ecef_m(lat0, lon0);
  const double phi = lat0 * kRadPerDeg;
  const double lambda = lon0 * kRadPerDeg;
  const Eigen::Vector3d east(-std::sin(lambda), std::cos(lambda), 0.0);
  const Eigen::Vector3d north(-std::sin(phi) * std::cos(lambda), -std::sin(phi) * std::sin(lambda),
                              std::cos(phi));
  return {east.dot(d), north.dot(d)};
}

TEST(LocalFrameTest, OriginIsZero) {
  const LocalTangentFrame frame(49.4613, 11.1109);
  EXPECT_EQ(frame.east_north_m(49.4613, 11.1109), Eigen::Vector2d::Zero());
}

TEST(LocalFrameTest, AgreesWithTheExactTangentPlaneWithinItsStatedError) {
  for (const double lat0 : {0.0, 32.1178, 49.4613, -55.0}) {
    const double lon0 = 11.1109;
    const LocalTangentFrame frame(lat0, lon0);
    for (const double bearing_deg : {0.0, 37.0, 90.0, 200.0, 315.0}) {
      for (const double distance_m : {10.0, 100.0, 1000.0}) {
        // A point roughly distance_m away along the bearing.
        const double lat = lat0 + distance_m * std::cos(bearing_deg * kRadPerDeg) / 111'000.0;
        const double lon = lon0 + distance_m * std::sin(bearing_deg * kRadPerDeg) /
                                      (111'000.0 * std::cos(lat0 * kRadPerDeg));
        const Eigen::Vector2d exact = exact_east_north_m(lat0, lon0, lat, lon);
        const double tolerance_m = distance_m <= 100.0 ? 0.002 : 0.2;
        EXPECT_LT((frame.east_north_m(lat, lon) - exact).norm(), tolerance_m)
            << lat0 << " " << bearing_deg << " " << distance_m;
      }
    }
  }
}

TEST(LocalFrameTest, LatitudeLongitudeIsTheInverseOfEastNorth) {
  const LocalTangentFrame frame(47.0, 8.0);
  for (const Eigen::Vector2d& east_north_m :
       {Eigen::Vector2d(0.0, 0.0), Eigen::Vector2d(65.0, 0.0), Eigen::Vector2d(-300.0, 1200.0)}) {
    const Eigen::Vector2d lat_lon = frame.latitude_longitude_deg(east_north_m);
    EXPECT_LT((frame.east_north_m(lat_lon.x(), lat_lon.y()) - east_north_m).norm(), 1e-9);
  }
  EXPECT_GT(frame.latitude_longitude_deg({0.0, 100.0}).x(), 47.0);  // north is up in latitude
  EXPECT_GT(frame.latitude_longitude_deg({100.0, 0.0}).y(), 8.0);   // east is up in longitude
}

}  // namespace
}  // namespace pedonav::formats
