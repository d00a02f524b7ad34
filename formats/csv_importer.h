#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/sample.h"
#include "formats/source.h"

namespace pedonav::formats {

// Unit of the timestamps in a file; samples always leave the importer in nanoseconds.
enum class TimeUnit { kSeconds, kMilliseconds, kMicroseconds, kNanoseconds };

// "s", "ms", "us", "ns" (exactly, as in manifests and on the command line); nullopt otherwise.
std::optional<TimeUnit> parse_time_unit(std::string_view text);
std::string_view time_unit_name(TimeUnit unit);

// How to read a file; the defaults detect everything.
struct CsvOptions {
  std::string columns;                // field roles in order, e.g. "t,_,x,y,z" ('_' ignores a
                                      // field; extra fields are ignored); empty = header or t,x,y,z
  std::optional<TimeUnit> time_unit;  // empty = detect from the median sampling interval
  std::size_t skip_lines = 0;         // physical lines skipped unread before anything else
};

// What the importer found, to show the user what it assumed.
struct CsvReport {
  char delimiter = ',';  // ',', ';', '\t', or ' ' for runs of spaces and tabs
  bool has_header = false;
  TimeUnit time_unit = TimeUnit::kSeconds;
  bool time_unit_detected = false;       // false when given in the options
  std::size_t samples = 0;               // samples returned
  std::size_t duplicate_timestamps = 0;  // rows dropped: logged twice, or no ns left to spread
  std::size_t spread_samples = 0;        // readings that shared a timestamp, spread before it
  std::size_t repeated_from_line = 0;    // where a verbatim copy of the first lines starts; 0: none
  std::size_t repeated_lines = 0;        // lines of that copy, dropped
  double median_rate_hz = 0.0;           // 1 / median interval; 0 with fewer than two samples
  std::int64_t first_t_ns = 0;
  std::int64_t last_t_ns = 0;
};

struct CsvStream {
  std::vector<core::Sample> samples;  // t_ns strictly increasing, all of the given sensor
  CsvReport report;
};

// Reads one sensor's samples, one per line: fields separated by ',', ';', tab or runs of spaces
// (detected from the first lines), '#'/'%' comment lines and blank lines skipped anywhere, an
// optional header (a first line that is not all numbers) that maps t/time/timestamp,x,y,z by name
// when options.columns is empty, else fields t,x,y,z in order. Integral timestamps are exact in
// int64 and decimal ones exact to the nanosecond; without options.time_unit the unit is the one in
// which the median interval is that of 4-2000 Hz. Values are not converted: the file must hold
// canonical units. Throws ImportError, naming the line and what was expected, for anything it
// cannot read faithfully: no samples, a malformed, short or non-finite field, a timestamp going
// backwards, an unrecognisable rate, a line over 1 MiB (binary input). A row repeated verbatim is
// dropped; distinct readings sharing a timestamp are spread before it (finish_stream in
// formats/sample_stream.h); a file that repeats its first lines verbatim after its last (written
// twice) keeps one copy. The report counts each of these.
CsvStream read_csv(const Source& source, core::Sensor sensor, const CsvOptions& options);

}  // namespace pedonav::formats
