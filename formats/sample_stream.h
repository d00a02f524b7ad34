#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "core/sample.h"

namespace pedonav::formats {

// One reading as an importer found it, on the file's line `line`, already in canonical units.
struct TimedRow {
  std::int64_t t_ns = 0;
  Eigen::Vector3d value = Eigen::Vector3d::Zero();
  std::size_t line = 0;
};

// What finish_stream did to make the timestamps strictly increasing.
struct StreamTiming {
  std::size_t duplicate_rows = 0;  // the same time and values as the row before: dropped
  std::size_t spread_samples = 0;  // distinct readings that shared a timestamp: moved earlier
  std::size_t unspread_rows = 0;   // shared a timestamp with no nanosecond to spare: dropped
  double median_rate_hz = 0.0;     // 1 / median interval of the result; 0 below two samples
};

struct SensorStream {
  std::vector<core::Sample> samples;  // t_ns strictly increasing
  StreamTiming timing;
};

// Rows in non-decreasing time order to samples with strictly increasing timestamps. A row equal to
// the one before it in time and values was logged twice and is dropped. Distinct readings that
// share a timestamp were stamped by a clock coarser than the sampling (Navigine's Xiaomi logs
// stamp bursts of ~8 samples with one millisecond): a burst of k stamped t after the previous
// timestamp p was delivered at t and measured before it, so it is spread over (p, t] at a spacing
// of min((t − p)/k, the stream's mean interval) and ends at t. That keeps every reading and the
// time base; dropping all but one would lose 7 of 8 samples.
SensorStream finish_stream(const std::vector<TimedRow>& rows, core::Sensor sensor);

// 1 / the median interval between consecutive samples; 0 with fewer than two.
double median_rate_hz(const std::vector<core::Sample>& samples);

// Collects one sensor's rows from a file, rejecting a timestamp earlier than the previous one with
// the file, the line and both times.
class RowCollector {
 public:
  RowCollector(std::string file, std::string what)
      : file_(std::move(file)), what_(std::move(what)) {}

  void add(std::int64_t t_ns, const Eigen::Vector3d& value, std::size_t line);
  const std::vector<TimedRow>& rows() const { return rows_; }

 private:
  std::string file_;
  std::string what_;  // "ACCE", "TYPE_GYROSCOPE": names the record kind in messages
  std::vector<TimedRow> rows_;
};

// Seconds with up to 9 decimals, trailing zeros removed ("12.5", "-0.000001").
std::string format_seconds(std::int64_t t_ns);

}  // namespace pedonav::formats
