#include "formats/csv_importer.h"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <limits>
#include <system_error>
#include <tuple>
#include <utility>

#include "formats/import_error.h"
#include "formats/line_reader.h"
#include "formats/sample_stream.h"
#include "formats/text_fields.h"

namespace pedonav::formats {
namespace {

// Enough lines to see past a header and a first odd row when choosing the delimiter.
constexpr std::size_t kDetectionLines = 8;
// Resolution of the fractional part of a timestamp: 18 decimals is below a nanosecond in any unit
// and still fits in an int64.
constexpr int kFracDigits = 18;
constexpr std::int64_t kFracScale = 1'000'000'000'000'000'000;

using Fields = std::vector<std::string_view>;

// A timestamp in file units, exactly as written (to 1e-18): value = whole + frac / 1e18 with
// 0 <= frac < 1e18. Integral timestamps are kept exactly, unlike in a double (epoch nanoseconds
// exceed 2^53); comparing the members in order compares the values.
struct RawTime {
  std::int64_t whole = 0;
  std::int64_t frac = 0;
  bool operator<(const RawTime& other) const {
    return std::tie(whole, frac) < std::tie(other.whole, other.frac);
  }
};

struct RawRow {
  RawTime t;
  Eigen::Vector3d value = Eigen::Vector3d::Zero();
  std::size_t line = 0;
};

struct Line {
  std::size_t number = 0;  // 1-based physical line
  std::string text;        // trimmed, neither blank nor a comment
};

bool is_digit(char c) { return c >= '0' && c <= '9'; }

bool all_numeric(const Fields& fields) {
  return std::all_of(fields.begin(), fields.end(), [](std::string_view field) {
    double value = 0.0;
    return parse_double(field, value) != NumberStatus::kNotNumber;
  });
}

// Decimal timestamps ("1610799669.641617700") are read digit by digit so that they stay exact;
// anything else (an exponent) goes through a double.
NumberStatus parse_time(std::string_view text, RawTime& time) {
  std::string_view digits = text;
  const bool negative = !digits.empty() && digits.front() == '-';
  if (negative || (!digits.empty() && digits.front() == '+')) digits.remove_prefix(1);
  const std::size_t point = digits.find('.');
  const std::string_view whole_digits = digits.substr(0, point);
  const std::string_view frac_digits =
      point == std::string_view::npos ? std::string_view{} : digits.substr(point + 1);
  const bool fixed_point = whole_digits.size() + frac_digits.size() > 0 &&
                           std::all_of(whole_digits.begin(), whole_digits.end(), is_digit) &&
                           std::all_of(frac_digits.begin(), frac_digits.end(), is_digit);
  if (fixed_point) {
    std::int64_t whole = 0;
    if (!whole_digits.empty() &&
        std::from_chars(whole_digits.data(), whole_digits.data() + whole_digits.size(), whole).ec !=
            std::errc{}) {
      return NumberStatus::kOutOfRange;  // all digits, so only the range can fail
    }
    const std::string_view kept = frac_digits.substr(0, kFracDigits);
    std::int64_t frac = 0;
    std::from_chars(kept.data(), kept.data() + kept.size(), frac);
    for (std::size_t i = kept.size(); i < kFracDigits; ++i) frac *= 10;
    if (!negative) {
      time = {whole, frac};
    } else if (frac == 0) {
      time = {-whole, 0};
    } else {
      time = {-whole - 1, kFracScale - frac};
    }
    return NumberStatus::kOk;
  }
  double value = 0.0;
  const NumberStatus status = parse_double(text, value);
  if (status != NumberStatus::kOk) return status;
  const double whole = std::floor(value);
  if (!(whole > -9.2e18 && whole < 9.2e18)) return NumberStatus::kOutOfRange;
  time.whole = static_cast<std::int64_t>(whole);
  time.frac =
      static_cast<std::int64_t>(std::llround((value - whole) * static_cast<double>(kFracScale)));
  if (time.frac >= kFracScale) {
    time.frac -= kFracScale;
    ++time.whole;
  }
  return NumberStatus::kOk;
}

int decimals(TimeUnit unit) {
  switch (unit) {
    case TimeUnit::kSeconds:
      return 9;
    case TimeUnit::kMilliseconds:
      return 6;
    case TimeUnit::kMicroseconds:
      return 3;
    case TimeUnit::kNanoseconds:
      return 0;
  }
  return 0;
}

std::int64_t pow10(int exponent) {
  std::int64_t result = 1;
  for (int i = 0; i < exponent; ++i) result *= 10;
  return result;
}

// Rounds to the nearest nanosecond (halves up); false when the result does not fit in int64.
bool to_ns(const RawTime& time, TimeUnit unit, std::int64_t& t_ns) {
  const std::int64_t scale = pow10(decimals(unit));
  const std::int64_t divisor = pow10(kFracDigits - decimals(unit));
  const std::int64_t frac_ns = (time.frac + divisor / 2) / divisor;
  constexpr std::int64_t kMax = std::numeric_limits<std::int64_t>::max();
  constexpr std::int64_t kMin = std::numeric_limits<std::int64_t>::min();
  if (time.whole > (kMax - frac_ns) / scale || time.whole < kMin / scale) return false;
  t_ns = time.whole * scale + frac_ns;
  return true;
}

// Requires later >= earlier. The unsigned difference is exact even across the whole int64 range.
double raw_interval(const RawTime& earlier, const RawTime& later) {
  const std::uint64_t whole =
      static_cast<std::uint64_t>(later.whole) - static_cast<std::uint64_t>(earlier.whole);
  return static_cast<double>(whole) +
         static_cast<double>(later.frac - earlier.frac) / static_cast<double>(kFracScale);
}

double median(std::vector<double>& values) {
  const auto middle = values.begin() + static_cast<std::ptrdiff_t>(values.size() / 2);
  std::nth_element(values.begin(), middle, values.end());
  return *middle;
}

// The delimiter under which most of the first lines read as two or more numbers (ties in the order
// ',', ';', tab, blanks). When none does (a header alone, malformed data), the first delimiter
// character present, so that the errors that follow name the right fields.
char detect_delimiter(const std::vector<Line>& lines, Fields& fields) {
  constexpr std::array<char, 4> kDelimiters = {',', ';', '\t', ' '};
  char best = ' ';
  std::size_t best_score = 0;
  for (const char delimiter : kDelimiters) {
    std::size_t score = 0;
    for (const Line& line : lines) {
      split(line.text, delimiter, fields);
      if (fields.size() >= 2 && all_numeric(fields)) ++score;
    }
    if (score > best_score) {
      best = delimiter;
      best_score = score;
    }
  }
  if (best_score > 0) return best;
  for (const char delimiter : {',', ';', '\t'}) {
    if (lines.front().text.find(delimiter) != std::string::npos) return delimiter;
  }
  return ' ';
}

// Where t, x, y and z are among a line's fields.
struct ColumnMap {
  std::array<std::size_t, 4> index = {0, 1, 2, 3};  // of t, x, y, z
  std::size_t min_fields = 4;
  std::string layout = "t,x,y,z";  // roles in field order, for messages
};

constexpr std::string_view kRoles = "txyz";

// roles holds a role per field ('_' = ignored); nullopt unless it holds only "txyz_" and each of
// t, x, y, z exactly once.
std::optional<ColumnMap> map_roles(std::string_view roles) {
  if (roles.find_first_not_of("txyz_") != std::string_view::npos) return std::nullopt;
  ColumnMap map;
  map.min_fields = 0;
  map.layout.clear();
  for (std::size_t role = 0; role < kRoles.size(); ++role) {
    const std::size_t index = roles.find(kRoles[role]);
    if (index == std::string_view::npos || roles.find(kRoles[role], index + 1) != roles.npos) {
      return std::nullopt;
    }
    map.index[role] = index;
    map.min_fields = std::max(map.min_fields, index + 1);
  }
  for (const char role : roles) {
    if (!map.layout.empty()) map.layout += ',';
    map.layout += role;
  }
  return map;
}

ColumnMap parse_columns(const std::string& columns, const std::string& file) {
  Fields fields;
  split(columns, ',', fields);
  std::string roles;
  for (const std::string_view field : fields) roles += field.size() == 1 ? to_lower(field[0]) : '?';
  const std::optional<ColumnMap> map = map_roles(roles);
  if (!map) {
    throw ImportError(file, 0,
                      "invalid columns " + quote_field(columns) +
                          ": expected each of t, x, y, z exactly once and _ for an ignored field, "
                          "separated by commas, e.g. t,_,x,y,z");
  }
  return *map;
}

// Maps a header such as "time,seconds_elapsed,z,y,x" by name; nullopt unless it names all four.
std::optional<ColumnMap> map_header(const Fields& names) {
  std::string roles;
  for (std::string_view name : names) {
    if (name.size() >= 2 && name.front() == '"' && name.back() == '"') {
      name = trim(name.substr(1, name.size() - 2));
    }
    char role = '_';
    if (iequals(name, "t") || iequals(name, "time") || iequals(name, "timestamp")) {
      role = 't';
    } else if (name.size() == 1 && kRoles.find(to_lower(name[0])) != std::string_view::npos) {
      role = to_lower(name[0]);
    }
    // A second column with the same role (time and timestamp) is ignored: the first one wins.
    roles += roles.find(role) == std::string::npos ? role : '_';
  }
  return map_roles(roles);
}

// The next line that is neither blank nor a comment, trimmed; false at the end.
bool next_data_line(LineReader& reader, Line& line) {
  std::string_view text;
  while (reader.next(text)) {
    const std::string_view trimmed = trim(text);
    if (trimmed.empty() || trimmed.front() == '#' || trimmed.front() == '%') continue;
    line.number = reader.line_number();
    line.text.assign(trimmed);
    return true;
  }
  return false;
}

// Turns data lines into raw rows, checking each field and the order of the timestamps. A file
// that was written twice (Navigine's NexusShort1.log repeats itself from line 1205) is recognised
// when the timestamp jumps back to the first data line and every line from there repeats the first
// lines verbatim: the copy is dropped and reported. Any other jump back is an error.
class RowParser {
 public:
  RowParser(const std::string& file, char delimiter, ColumnMap map)
      : file_(file), delimiter_(delimiter), map_(std::move(map)) {}

  void parse(const Line& line) {
    const std::size_t hash = std::hash<std::string_view>{}(line.text);
    if (repeated_lines_ > 0) {
      const std::size_t original = repeated_lines_ % hashes_.size();
      if (hash != hashes_[original]) {
        throw ImportError(file_, line.number,
                          "differs from line " + std::to_string(rows_[original].line) +
                              ", although the lines from line " +
                              std::to_string(repeated_from_line_) +
                              " repeat the file's first samples; expected timestamps in "
                              "non-decreasing order");
      }
      ++repeated_lines_;
      return;
    }
    split(line.text, delimiter_, fields_);
    if (fields_.size() < map_.min_fields) {
      throw ImportError(file_, line.number,
                        "found " + std::to_string(fields_.size()) + " field" +
                            (fields_.size() == 1 ? "" : "s") + "; expected at least " +
                            std::to_string(map_.min_fields) + " (" + map_.layout + ")");
    }
    RawRow row;
    row.line = line.number;
    const std::string_view t_text = fields_[map_.index[0]];
    check(parse_time(t_text, row.t), 0, line.number);
    for (std::size_t axis = 0; axis < 3; ++axis) {
      double value = 0.0;
      check(parse_double(fields_[map_.index[axis + 1]], value), axis + 1, line.number);
      row.value[static_cast<Eigen::Index>(axis)] = value;
    }
    if (!rows_.empty() && row.t < rows_.back().t) {
      if (hash == hashes_.front()) {
        repeated_from_line_ = line.number;
        repeated_lines_ = 1;
        return;
      }
      throw ImportError(file_, line.number,
                        "timestamp " + quote_field(t_text) + " is earlier than " +
                            quote_field(previous_t_text_) + " on line " +
                            std::to_string(rows_.back().line) +
                            "; expected timestamps in non-decreasing order");
    }
    previous_t_text_.assign(t_text);  // reuses its capacity: no allocation per line
    rows_.push_back(row);
    hashes_.push_back(hash);
  }

  const std::vector<RawRow>& rows() const { return rows_; }
  std::size_t repeated_from_line() const { return repeated_from_line_; }
  std::size_t repeated_lines() const { return repeated_lines_; }

 private:
  void check(NumberStatus status, std::size_t role, std::size_t line) const {
    if (status == NumberStatus::kOk) return;
    const std::size_t index = map_.index[role];
    throw ImportError(file_, line,
                      "field " + std::to_string(index + 1) + " (" + quote_field(fields_[index]) +
                          ") " + std::string(describe(status)) + "; expected " + map_.layout);
  }

  const std::string& file_;
  char delimiter_;
  ColumnMap map_;
  Fields fields_;
  std::vector<RawRow> rows_;
  std::vector<std::size_t> hashes_;  // of each row's line, to recognise a repeated file
  std::string previous_t_text_;
  std::size_t repeated_from_line_ = 0;
  std::size_t repeated_lines_ = 0;
};

// The unit in which the median positive interval is a phone's sampling interval (5-1000 Hz, with
// some margin either side).
TimeUnit detect_time_unit(const std::vector<RawRow>& rows, const std::string& file) {
  struct UnitRange {
    TimeUnit unit;
    double min_interval;
    double max_interval;
  };
  constexpr std::array<UnitRange, 4> kRanges = {{{TimeUnit::kSeconds, 0.0005, 0.25},
                                                 {TimeUnit::kMilliseconds, 0.5, 250.0},
                                                 {TimeUnit::kMicroseconds, 500.0, 250'000.0},
                                                 {TimeUnit::kNanoseconds, 5e5, 2.5e8}}};
  std::vector<double> intervals;
  intervals.reserve(rows.size());
  for (std::size_t i = 1; i < rows.size(); ++i) {
    const double interval = raw_interval(rows[i - 1].t, rows[i].t);
    if (interval > 0.0) intervals.push_back(interval);
  }
  if (intervals.empty()) {
    throw ImportError(file, 0,
                      "cannot detect the time unit from a single distinct timestamp; pass the "
                      "time unit (s, ms, us or ns)");
  }
  const double interval = median(intervals);
  for (const UnitRange& range : kRanges) {
    if (interval >= range.min_interval && interval <= range.max_interval) return range.unit;
  }
  throw ImportError(file, 0,
                    "the sampling rate could not be recognised: the median interval between "
                    "timestamps, " +
                        format_significant(interval, 6) +
                        ", is not that of 5-1000 Hz in s, ms, us or ns; pass the time unit "
                        "explicitly (s, ms, us or ns)");
}

}  // namespace

std::optional<TimeUnit> parse_time_unit(std::string_view text) {
  for (const TimeUnit unit : {TimeUnit::kSeconds, TimeUnit::kMilliseconds, TimeUnit::kMicroseconds,
                              TimeUnit::kNanoseconds}) {
    if (text == time_unit_name(unit)) return unit;
  }
  return std::nullopt;
}

std::string_view time_unit_name(TimeUnit unit) {
  switch (unit) {
    case TimeUnit::kSeconds:
      return "s";
    case TimeUnit::kMilliseconds:
      return "ms";
    case TimeUnit::kMicroseconds:
      return "us";
    case TimeUnit::kNanoseconds:
      return "ns";
  }
  return "unknown";
}

CsvStream read_csv(const Source& source, core::Sensor sensor, const CsvOptions& options) {
  const std::string& file_name = source.name;
  std::optional<ColumnMap> columns;
  if (!options.columns.empty()) columns = parse_columns(options.columns, file_name);

  LineReader reader(source.bytes, file_name);
  std::string_view skipped;
  for (std::size_t i = 0; i < options.skip_lines && reader.next(skipped); ++i) {
  }
  std::vector<Line> head;
  Line line;
  while (head.size() < kDetectionLines && next_data_line(reader, line)) head.push_back(line);
  if (head.empty()) {
    throw ImportError(file_name, 0,
                      "no data: the file is empty or holds only blank and comment lines; "
                      "expected one t,x,y,z sample per line");
  }

  CsvStream stream;
  CsvReport& report = stream.report;
  Fields fields;
  report.delimiter = detect_delimiter(head, fields);
  split(head.front().text, report.delimiter, fields);
  report.has_header = !all_numeric(fields);
  if (!columns && report.has_header) columns = map_header(fields);

  RowParser parser(file_name, report.delimiter, columns.value_or(ColumnMap{}));
  for (std::size_t i = report.has_header ? 1 : 0; i < head.size(); ++i) parser.parse(head[i]);
  while (next_data_line(reader, line)) parser.parse(line);
  const std::vector<RawRow>& rows = parser.rows();
  if (rows.empty()) {
    throw ImportError(file_name, 0,
                      "no samples: only a header (line " + std::to_string(head.front().number) +
                          "); expected sample lines after it");
  }

  report.time_unit_detected = !options.time_unit.has_value();
  report.time_unit = options.time_unit ? *options.time_unit : detect_time_unit(rows, file_name);
  std::vector<TimedRow> timed;
  timed.reserve(rows.size());
  for (const RawRow& row : rows) {
    std::int64_t t_ns = 0;
    if (!to_ns(row.t, report.time_unit, t_ns)) {
      throw ImportError(file_name, row.line,
                        "timestamp does not fit in 64-bit nanoseconds with time unit " +
                            std::string(time_unit_name(report.time_unit)) +
                            "; expected a time within 292 years of the epoch");
    }
    timed.push_back({t_ns, row.value, row.line});
  }
  SensorStream finished = finish_stream(timed, sensor);
  stream.samples = std::move(finished.samples);
  report.samples = stream.samples.size();
  report.duplicate_timestamps = finished.timing.duplicate_rows + finished.timing.unspread_rows;
  report.spread_samples = finished.timing.spread_samples;
  report.repeated_from_line = parser.repeated_from_line();
  report.repeated_lines = parser.repeated_lines();
  report.first_t_ns = stream.samples.front().t_ns;
  report.last_t_ns = stream.samples.back().t_ns;
  report.median_rate_hz = finished.timing.median_rate_hz;
  return stream;
}

}  // namespace pedonav::formats
