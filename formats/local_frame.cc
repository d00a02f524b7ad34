#include "formats/local_frame.h"

#include <cmath>
#include <numbers>

namespace pedonav::formats {
namespace {

constexpr double kSemiMajorAxisM = 6378137.0;        // WGS84 a
constexpr double kFlattening = 1.0 / 298.257223563;  // WGS84 f
constexpr double kEccentricitySq = kFlattening * (2.0 - kFlattening);
constexpr double kRadPerDeg = std::numbers::pi / 180.0;

}  // namespace

LocalTangentFrame::LocalTangentFrame(double origin_latitude_deg, double origin_longitude_deg)
    : origin_latitude_deg_(origin_latitude_deg), origin_longitude_deg_(origin_longitude_deg) {
  const double sin_latitude = std::sin(origin_latitude_deg * kRadPerDeg);
  const double w = 1.0 - kEccentricitySq * sin_latitude * sin_latitude;
  const double prime_vertical_radius_m = kSemiMajorAxisM / std::sqrt(w);
  const double meridian_radius_m = kSemiMajorAxisM * (1.0 - kEccentricitySq) / (w * std::sqrt(w));
  metres_per_deg_north_ = meridian_radius_m * kRadPerDeg;
  metres_per_deg_east_ =
      prime_vertical_radius_m * std::cos(origin_latitude_deg * kRadPerDeg) * kRadPerDeg;
}

Eigen::Vector2d LocalTangentFrame::east_north_m(double latitude_deg, double longitude_deg) const {
  return {(longitude_deg - origin_longitude_deg_) * metres_per_deg_east_,
          (latitude_deg - origin_latitude_deg_) * metres_per_deg_north_};
}

Eigen::Vector2d LocalTangentFrame::latitude_longitude_deg(
    const Eigen::Vector2d& east_north_m) const {
  return {origin_latitude_deg_ + east_north_m.y() / metres_per_deg_north_,
          origin_longitude_deg_ + east_north_m.x() / metres_per_deg_east_};
}

}  // namespace pedonav::formats
