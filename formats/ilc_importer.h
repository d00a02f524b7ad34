#pragma once

#include "formats/recording.h"
#include "formats/source.h"

namespace pedonav::formats {

// Reads a Microsoft Indoor Location Competition 2020 path file: '#' header lines (device, start
// and end time), then tab-separated records `unix_ms TYPE v1 v2 v3 [accuracy]`. TYPE_ACCELEROMETER
// (m/s² with gravity), TYPE_GYROSCOPE (rad/s) and TYPE_MAGNETIC_FIELD (µT) are Android's
// calibrated streams, already canonical; their *_UNCALIBRATED twins, the rotation vector, Wi-Fi,
// beacons and other records are counted and skipped. `unix_ms TYPE_WAYPOINT x_m y_m` lines are
// the reference positions, in the site map's metric frame (the last one is often written after
// later sensor records; waypoints are sorted). The clock is Unix time. Throws ImportError naming
// the line for a malformed sensor or waypoint record or a sensor going back in time, and naming
// the file when it holds no accelerometer record.
Recording read_ilc(const Source& source);

}  // namespace pedonav::formats
