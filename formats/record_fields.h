#pragma once

#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

#include "formats/import_error.h"
#include "formats/line_reader.h"
#include "formats/source.h"
#include "formats/text_fields.h"

namespace pedonav::formats {

// The fields of one record of a line-oriented log (ilc, ipin), with the checks every such importer
// makes and their messages: how many fields a record has, and numbers that do not parse, each
// reported as an ImportError at file:line with the record's layout.
class RecordFields {
 public:
  explicit RecordFields(const std::string& file) : file_(file) {}

  void split(std::string_view line, char delimiter) { formats::split(line, delimiter, fields_); }
  std::size_t size() const { return fields_.size(); }
  std::string_view operator[](std::size_t index) const { return fields_[index]; }

  void require(std::size_t count, std::size_t line, std::string_view layout) const {
    if (fields_.size() >= count) return;
    throw ImportError(
        file_, line,
        "found " + std::to_string(fields_.size()) + " fields; expected " + std::string(layout));
  }

  double number(std::size_t index, std::size_t line, std::string_view layout) const {
    double value = 0.0;
    const NumberStatus status = parse_double(fields_[index], value);
    if (status != NumberStatus::kOk) fail(index, status, line, layout);
    return value;
  }

  [[noreturn]] void fail(std::size_t index, NumberStatus status, std::size_t line,
                         std::string_view layout) const {
    throw ImportError(file_, line,
                      "field " + std::to_string(index + 1) + " (" + quote_field(fields_[index]) +
                          ") " + std::string(describe(status)) + "; expected " +
                          std::string(layout));
  }

 private:
  const std::string& file_;
  std::vector<std::string_view> fields_;
};

// Feeds every line of the source to parser.parse(line, line_number) and returns parser.finish().
template <typename Parser>
auto read_records(const Source& source, Parser& parser) {
  LineReader reader(source.bytes, source.name);
  std::string_view line;
  while (reader.next(line)) parser.parse(line, reader.line_number());
  return parser.finish();
}

}  // namespace pedonav::formats
