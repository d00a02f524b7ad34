#pragma once

#include <Eigen/Core>

namespace pedonav::api {

// Latitude and longitude (WGS84, degrees) to east/north metres on the plane tangent to the
// ellipsoid at an origin, for comparing a walk with reference positions. It scales the angular
// offsets by the meridian and prime-vertical radii of curvature at the origin: the error grows
// with the square of the distance (and with the latitude); below 60° it stays under 2 mm at 100 m
// and 0.2 m at 1 km, far below what pedestrian dead reckoning resolves. Heights are ignored.
class LocalTangentFrame {
 public:
  LocalTangentFrame(double origin_latitude_deg, double origin_longitude_deg);

  Eigen::Vector2d east_north_m(double latitude_deg, double longitude_deg) const;

 private:
  double origin_latitude_deg_;
  double origin_longitude_deg_;
  double metres_per_deg_north_;
  double metres_per_deg_east_;
};

}  // namespace pedonav::api
