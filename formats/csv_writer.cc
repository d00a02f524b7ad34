#include "formats/csv_writer.h"

#include <array>
#include <charconv>
#include <cstdint>
#include <string>

#include "formats/text_fields.h"

namespace pedonav::formats {
namespace {

constexpr std::uint64_t kNsPerSecond = 1'000'000'000;
constexpr int kValueDigits = 10;  // relative error <= 5e-10 on read-back

// t in seconds with 9 decimals, from the integer so no digit is lost to a double (epoch
// nanoseconds need 19 significant digits).
void append_seconds(std::string& line, std::int64_t t_ns) {
  // The magnitude as unsigned: -INT64_MIN does not fit in int64.
  const std::uint64_t magnitude =
      t_ns < 0 ? 0 - static_cast<std::uint64_t>(t_ns) : static_cast<std::uint64_t>(t_ns);
  if (t_ns < 0) line += '-';
  line += std::to_string(magnitude / kNsPerSecond);
  const std::string fraction = std::to_string(magnitude % kNsPerSecond);
  line += '.';
  line.append(9 - fraction.size(), '0');
  line += fraction;
}

}  // namespace

void write_csv_stream(std::ostream& out, const std::vector<core::Sample>& samples) {
  write_csv_header(out);
  write_csv_rows(out, samples);
}

void write_csv_header(std::ostream& out) { out << "t,x,y,z\n"; }

void write_csv_rows(std::ostream& out, std::span<const core::Sample> samples) {
  std::string line;
  for (const core::Sample& sample : samples) {
    line.clear();
    append_seconds(line, sample.t_ns);
    for (int axis = 0; axis < 3; ++axis) {
      line += ',';
      append_significant(line, sample.value[axis], kValueDigits);
    }
    line += '\n';
    out.write(line.data(), static_cast<std::streamsize>(line.size()));
  }
}

std::string trajectory_csv(const std::vector<core::Step>& steps) {
  std::string csv = "index,t_s,x_m,y_m,heading_rad,length_m\n";
  for (const core::Step& step : steps) {
    csv += std::to_string(step.index) + ',';
    append_seconds(csv, step.t_ns);
    csv += ',' + format_number("%.4f", step.position_m.x()) + ',' +
           format_number("%.4f", step.position_m.y()) + ',' +
           format_number("%.6f", step.heading_rad) + ',' + format_number("%.4f", step.length_m) +
           '\n';
  }
  return csv;
}

}  // namespace pedonav::formats
