#pragma once

#include "formats/export_files.h"
#include "formats/recording.h"

namespace pedonav::formats {

// Reads a Sensor Logger app export: a ZIP archive of it, or its folder. Files are CSV with a header
// naming the columns, `time` (epoch nanoseconds) first and the axes in any order (the app writes
// `time,seconds_elapsed,z,y,x` or `time,z,y,x`), mapped by name. Gyroscope.csv (rad/s) and
// Magnetometer.csv (µT) are taken as they are.
//
// Acceleration with gravity comes from TotalAcceleration.csv when present, otherwise from
// Accelerometer.csv, which the app writes with gravity removed: Gravity.csv is then added back
// (interpolated to the accelerometer's timestamps; the app writes both with the same ones). Units
// are detected, not assumed: |gravity| ≈ 1 means g (scaled by 9.80665), ≈ 9.8 means m/s²; without
// Gravity.csv, the mean |acceleration| over the stillest second decides. Sign: iOS reports
// acceleration with the opposite sign to Android's. With Orientation.csv (the OS's attitude, world
// z up) the body's up direction is known and Android's convention, acceleration along +up at rest,
// is checked; without it, a static stretch with gravity on the z axis is taken as screen up
// (+z), and otherwise Metadata.csv's platform decides. Every decision is a note in the report.
//
// Throws ImportError naming the file (and line) for a missing accelerometer, a malformed or
// out-of-order row, a missing column, or units that cannot be recognised.
Recording read_sensorlogger(const ExportFiles& files);

}  // namespace pedonav::formats
