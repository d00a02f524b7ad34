#pragma once

#include <Eigen/Core>

namespace pedonav::formats {

// Latitude and longitude (WGS84, degrees) to east/north metres on the plane tangent to the
// ellipsoid at an origin, for comparing a walk with reference positions. It scales the angular
// offsets by the meridian and prime-vertical radii of curvature at the origin: the error grows
// with the square of the distance (and with the latitude); below 60° it stays under 2 mm at 100 m
// and 0.2 m at 1 km, far below what pedestrian dead reckoning resolves. Heights are ignored. The
// same plane both ways: reference positions into the walk's frame, the walk's track out to WGS84.
class LocalTangentFrame {
 public:
  LocalTangentFrame(double origin_latitude_deg, double origin_longitude_deg);

  Eigen::Vector2d east_north_m(double latitude_deg, double longitude_deg) const;
  // The inverse: (latitude, longitude) in degrees of a point east/north metres from the origin.
  Eigen::Vector2d latitude_longitude_deg(const Eigen::Vector2d& east_north_m) const;

 private:
  double origin_latitude_deg_;
  double origin_longitude_deg_;
  double metres_per_deg_north_;
  double metres_per_deg_east_;
};

}  // namespace pedonav::formats
