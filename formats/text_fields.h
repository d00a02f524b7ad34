#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace pedonav::formats {

// Field-level helpers shared by the text importers. Numbers are read with std::from_chars, so they
// do not depend on the locale; a leading '+' is accepted because some loggers write it.
enum class NumberStatus { kOk, kNotNumber, kNotFinite, kOutOfRange };

// "is not a number", "is not a finite number", "is out of range" (for messages).
std::string_view describe(NumberStatus status);

bool is_blank(char c);  // space, tab or carriage return
std::string_view trim(std::string_view text);
char to_lower(char c);
bool iequals(std::string_view a, std::string_view b);

// The field as it can be shown in a message: quoted, non-printable bytes escaped, cut to 40 bytes.
std::string quote_field(std::string_view text);
// One number through a printf spec such as "%.2f", for messages and reports.
std::string format_number(const char* spec, double value);
// `value` with `digits` significant digits, shortest form (to_chars general: "0.01", "1e+06").
void append_significant(std::string& out, double value, int digits);
std::string format_significant(double value, int digits);

// Splits a line (already trimmed) into trimmed fields; delimiter ' ' stands for runs of spaces and
// tabs. fields is reused to avoid an allocation per line.
void split(std::string_view line, char delimiter, std::vector<std::string_view>& fields);

// The whole field as a double; kNotFinite for NaN and infinities.
NumberStatus parse_double(std::string_view text, double& value);

// Seconds written in decimal ("65093.5471", "-0.25", "1.5E-2") to integer nanoseconds. Plain
// decimals are converted digit by digit, exactly (rounded half up beyond 9 decimals); an exponent
// goes through a double (exact to ~1 ns for times below 1e6 s).
NumberStatus parse_seconds_ns(std::string_view text, std::int64_t& t_ns);

// A whole field of decimal digits (with an optional sign) as an int64.
NumberStatus parse_int64(std::string_view text, std::int64_t& value);

}  // namespace pedonav::formats
