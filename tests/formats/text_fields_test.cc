#include "formats/text_fields.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <string>
#include <vector>

namespace pedonav::formats {
namespace {

TEST(TextFieldsTest, ParsesDecimalSecondsExactlyToNanoseconds) {
  std::int64_t t_ns = 0;
  ASSERT_EQ(parse_seconds_ns("65093.5471", t_ns), NumberStatus::kOk);
  EXPECT_EQ(t_ns, 65'093'547'100'000);
  ASSERT_EQ(parse_seconds_ns("1610458369.552987400", t_ns), NumberStatus::kOk);
  EXPECT_EQ(t_ns, 1'610'458'369'552'987'400);
  ASSERT_EQ(parse_seconds_ns("-0.25", t_ns), NumberStatus::kOk);
  EXPECT_EQ(t_ns, -250'000'000);
  ASSERT_EQ(parse_seconds_ns("0.0000000015", t_ns), NumberStatus::kOk);
  EXPECT_EQ(t_ns, 2);  // rounded half up
  ASSERT_EQ(parse_seconds_ns(".5", t_ns), NumberStatus::kOk);
  EXPECT_EQ(t_ns, 500'000'000);
}

TEST(TextFieldsTest, ParsesSecondsInENotation) {
  std::int64_t t_ns = 0;
  ASSERT_EQ(parse_seconds_ns("1.234567890E1", t_ns), NumberStatus::kOk);
  EXPECT_EQ(t_ns, 12'345'678'900);
  ASSERT_EQ(parse_seconds_ns("+5E-3", t_ns), NumberStatus::kOk);
  EXPECT_EQ(t_ns, 5'000'000);
}

TEST(TextFieldsTest, RejectsWhatIsNotATime) {
  std::int64_t t_ns = 0;
  EXPECT_EQ(parse_seconds_ns("", t_ns), NumberStatus::kNotNumber);
  EXPECT_EQ(parse_seconds_ns(".", t_ns), NumberStatus::kNotNumber);
  EXPECT_EQ(parse_seconds_ns("12:00", t_ns), NumberStatus::kNotNumber);
  EXPECT_EQ(parse_seconds_ns("NaN", t_ns), NumberStatus::kNotFinite);
  EXPECT_EQ(parse_seconds_ns("99999999999", t_ns), NumberStatus::kOutOfRange);
  EXPECT_EQ(parse_seconds_ns("1e300", t_ns), NumberStatus::kOutOfRange);
}

TEST(TextFieldsTest, ParsesNumbersWholeOnly) {
  double value = 0.0;
  EXPECT_EQ(parse_double("+9.81", value), NumberStatus::kOk);
  EXPECT_EQ(value, 9.81);
  EXPECT_EQ(parse_double("9.81x", value), NumberStatus::kNotNumber);
  EXPECT_EQ(parse_double("inf", value), NumberStatus::kNotFinite);
  EXPECT_EQ(parse_double("1e999", value), NumberStatus::kOutOfRange);
  std::int64_t count = 0;
  EXPECT_EQ(parse_int64("1574570929727", count), NumberStatus::kOk);
  EXPECT_EQ(count, 1'574'570'929'727);
  EXPECT_EQ(parse_int64("15.5", count), NumberStatus::kNotNumber);
  EXPECT_EQ(parse_int64("99999999999999999999", count), NumberStatus::kOutOfRange);
}

TEST(TextFieldsTest, SplitsOnADelimiterOrOnRunsOfBlanks) {
  std::vector<std::string_view> fields;
  split("a, b ,,c", ',', fields);
  EXPECT_EQ(fields, (std::vector<std::string_view>{"a", "b", "", "c"}));
  split("1  2\t 3", ' ', fields);
  EXPECT_EQ(fields, (std::vector<std::string_view>{"1", "2", "3"}));
}

TEST(TextFieldsTest, QuotesFieldsSafelyForMessages) {
  EXPECT_EQ(quote_field("ab\x01"), "'ab\\x01'");
  EXPECT_EQ(quote_field(std::string(50, 'x')), "'" + std::string(40, 'x') + "...'");
}

}  // namespace
}  // namespace pedonav::formats
