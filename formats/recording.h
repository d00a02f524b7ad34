#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/sample.h"

namespace pedonav::formats {

// A true position recorded with the samples (ILC TYPE_WAYPOINT, IPIN POSI), on the samples' clock.
// position_m is in a local planar frame with x east and y north (metres): the file's own metric
// frame (ILC), or the east/north tangent plane at the first reference point for latitude and
// longitude (IPIN), which are then kept as well.
struct ReferencePosition {
  std::int64_t t_ns = 0;
  Eigen::Vector2d position_m = Eigen::Vector2d::Zero();
  std::optional<double> latitude_deg;
  std::optional<double> longitude_deg;
};

// One sensor's stream as imported.
struct StreamReport {
  core::Sensor sensor = core::Sensor::kAccelerometer;
  std::string source;  // file (and zip entry) it came from
  std::size_t samples = 0;
  double median_rate_hz = 0.0;
  std::int64_t first_t_ns = 0;
  std::int64_t last_t_ns = 0;
  std::string units;  // as assumed or detected, e.g. "m/s² with gravity, converted from g"
};

// What an importer found and assumed, for people: streams, time span, units, and notes on every
// repair or convention decision ("iOS sign convention detected: accelerometer negated").
struct ImportReport {
  std::string format;  // csv, ilc, ipin, sensorlogger, phyphox
  std::vector<StreamReport> streams;
  std::size_t reference_positions = 0;
  std::int64_t first_t_ns = 0;  // over all samples
  std::int64_t last_t_ns = 0;
  std::vector<std::string> notes;
};

// A recording in canonical form (core/sample.h), whatever file format it came in: all samples in
// time order across sensors (ties in sensor order, as core::StreamMerger breaks them), each
// sensor's timestamps strictly increasing, and any reference positions in time order.
struct Recording {
  std::vector<core::Sample> samples;
  std::vector<ReferencePosition> reference;
  ImportReport report;

  bool has(core::Sensor sensor) const;
};

// One sensor's samples (t_ns strictly increasing) as an importer hands them over.
struct SourcedStream {
  std::vector<core::Sample> samples;
  std::string source;  // for StreamReport
  std::string units;
};

// Builds a Recording: checks each stream's units (formats/plausibility.h: converted where certain,
// with a note, ImportError otherwise), merges the streams in time order (empty ones are skipped),
// sorts the reference positions, and fills the per-stream and time-span parts of the report.
Recording assemble_recording(std::string format, std::vector<SourcedStream> streams,
                             std::vector<ReferencePosition> reference,
                             std::vector<std::string> notes);

}  // namespace pedonav::formats
