#include "formats/text_fields.h"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <limits>
#include <system_error>

namespace pedonav::formats {
namespace {

// Error messages quote at most this much of a field, since it may be binary garbage.
constexpr std::size_t kMaxQuotedBytes = 40;
constexpr std::int64_t kNsPerS = 1'000'000'000;

bool is_digit(char c) { return c >= '0' && c <= '9'; }

bool all_digits(std::string_view text) { return std::all_of(text.begin(), text.end(), is_digit); }

}  // namespace

std::string_view describe(NumberStatus status) {
  switch (status) {
    case NumberStatus::kOk:
      return "is a number";
    case NumberStatus::kNotNumber:
      return "is not a number";
    case NumberStatus::kNotFinite:
      return "is not a finite number";
    case NumberStatus::kOutOfRange:
      return "is out of range";
  }
  return "is not a number";
}

bool is_blank(char c) { return c == ' ' || c == '\t' || c == '\r'; }

std::string_view trim(std::string_view text) {
  while (!text.empty() && is_blank(text.front())) text.remove_prefix(1);
  while (!text.empty() && is_blank(text.back())) text.remove_suffix(1);
  return text;
}

char to_lower(char c) { return c >= 'A' && c <= 'Z' ? static_cast<char>(c - 'A' + 'a') : c; }

bool iequals(std::string_view a, std::string_view b) {
  return std::equal(a.begin(), a.end(), b.begin(), b.end(),
                    [](char lhs, char rhs) { return to_lower(lhs) == to_lower(rhs); });
}

std::string quote_field(std::string_view text) {
  constexpr std::string_view kHex = "0123456789abcdef";
  std::string out = "'";
  for (const char c : text.substr(0, kMaxQuotedBytes)) {
    if (c >= ' ' && c <= '~') {
      out += c;
    } else {
      const auto byte = static_cast<unsigned char>(c);
      out += "\\x";
      out += kHex[byte >> 4];
      out += kHex[byte & 0xf];
    }
  }
  if (text.size() > kMaxQuotedBytes) out += "...";
  return out + "'";
}

void split(std::string_view line, char delimiter, std::vector<std::string_view>& fields) {
  fields.clear();
  if (delimiter == ' ') {
    std::size_t i = 0;
    while (i < line.size()) {
      const std::size_t start = i;
      while (i < line.size() && !is_blank(line[i])) ++i;
      fields.push_back(line.substr(start, i - start));
      while (i < line.size() && is_blank(line[i])) ++i;
    }
    return;
  }
  std::size_t start = 0;
  while (true) {
    const std::size_t end = line.find(delimiter, start);
    fields.push_back(trim(line.substr(start, end - start)));
    if (end == std::string_view::npos) return;
    start = end + 1;
  }
}

NumberStatus parse_double(std::string_view text, double& value) {
  if (text.size() > 1 && text[0] == '+' && text[1] != '-') text.remove_prefix(1);
  const char* const end = text.data() + text.size();
  const auto result = std::from_chars(text.data(), end, value);
  if (result.ptr != end || text.empty()) return NumberStatus::kNotNumber;
  if (result.ec == std::errc::result_out_of_range) return NumberStatus::kOutOfRange;
  if (result.ec != std::errc{}) return NumberStatus::kNotNumber;
  return std::isfinite(value) ? NumberStatus::kOk : NumberStatus::kNotFinite;
}

NumberStatus parse_seconds_ns(std::string_view text, std::int64_t& t_ns) {
  std::string_view digits = text;
  const bool negative = !digits.empty() && digits.front() == '-';
  if (negative || (!digits.empty() && digits.front() == '+')) digits.remove_prefix(1);
  const std::size_t point = digits.find('.');
  const std::string_view whole_digits = digits.substr(0, point);
  const std::string_view frac_digits =
      point == std::string_view::npos ? std::string_view{} : digits.substr(point + 1);
  if (whole_digits.size() + frac_digits.size() > 0 && all_digits(whole_digits) &&
      all_digits(frac_digits)) {
    constexpr std::int64_t kMaxWholeS = std::numeric_limits<std::int64_t>::max() / kNsPerS - 1;
    std::int64_t whole = 0;
    if (!whole_digits.empty() &&
        (std::from_chars(whole_digits.data(), whole_digits.data() + whole_digits.size(), whole)
                 .ec != std::errc{} ||
         whole > kMaxWholeS)) {
      return NumberStatus::kOutOfRange;
    }
    std::int64_t frac_ns = 0;
    for (std::size_t i = 0; i < 9; ++i) {
      frac_ns = frac_ns * 10 + (i < frac_digits.size() ? frac_digits[i] - '0' : 0);
    }
    if (frac_digits.size() > 9 && frac_digits[9] >= '5') ++frac_ns;
    const std::int64_t magnitude = whole * kNsPerS + frac_ns;
    t_ns = negative ? -magnitude : magnitude;
    return NumberStatus::kOk;
  }
  double seconds = 0.0;
  const NumberStatus status = parse_double(text, seconds);
  if (status != NumberStatus::kOk) return status;
  const double ns = seconds * static_cast<double>(kNsPerS);
  if (!(std::abs(ns) < 9.2e18)) return NumberStatus::kOutOfRange;
  t_ns = std::llround(ns);
  return NumberStatus::kOk;
}

NumberStatus parse_int64(std::string_view text, std::int64_t& value) {
  if (text.size() > 1 && text[0] == '+' && text[1] != '-') text.remove_prefix(1);
  const char* const end = text.data() + text.size();
  const auto result = std::from_chars(text.data(), end, value);
  if (result.ptr != end || text.empty()) return NumberStatus::kNotNumber;
  if (result.ec == std::errc::result_out_of_range) return NumberStatus::kOutOfRange;
  return result.ec == std::errc{} ? NumberStatus::kOk : NumberStatus::kNotNumber;
}

void append_significant(std::string& out, double value, int digits) {
  std::array<char, 32> buffer{};
  const auto result = std::to_chars(buffer.data(), buffer.data() + buffer.size(), value,
                                    std::chars_format::general, digits);
  out.append(buffer.data(), result.ptr);
}

std::string format_significant(double value, int digits) {
  std::string text;
  append_significant(text, value, digits);
  return text;
}

std::string format_number(const char* spec, double value) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, spec, value);
  return buffer;
}

}  // namespace pedonav::formats
