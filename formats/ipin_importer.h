#pragma once

#include "formats/recording.h"
#include "formats/source.h"

namespace pedonav::formats {

// Reads a GetSensorData log (IPIN competition tracks): '%' comment lines, then ';'-separated
// records ACCE;app_s;sensor_s;x;y;z;accuracy (m/s² with gravity), GYRO (rad/s), MAGN (µT) and
// POSI;app_s;counter;latitude;longitude;floor;building, the true position when the walker passed a
// landmark. Other records (AHRS, PRES, WIFI, BLE4, GNSS, ...) are counted and skipped.
//
// Clock: app_s is common to all sensors and to POSI but is stamped when the app reads a sample, so
// its intervals jitter (1-23 ms at 100 Hz); sensor_s intervals are the true sampling intervals.
// Samples therefore keep sensor_s, moved onto the app clock by the median of app_s − sensor_s (one
// offset for all sensors when their medians agree within 50 ms, as they do when the sensors share
// a clock; one per sensor otherwise). When a sensor's sensor_s goes back in time, app_s is used
// for every sensor. The report's notes say which. POSI positions become east/north metres around
// the first landmark (formats/local_frame.h), keeping latitude and longitude.
//
// Throws ImportError naming the line for a malformed ACCE/GYRO/MAGN/POSI record or an app time
// going back within a sensor, and naming the file when there is no ACCE record.
Recording read_ipin(const Source& source);

}  // namespace pedonav::formats
