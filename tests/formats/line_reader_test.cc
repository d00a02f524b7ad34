#include "formats/line_reader.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "formats/import_error.h"
#include "tests/formats/test_files.h"

namespace pedonav::formats {
namespace {

std::vector<std::string> lines_of(const std::string& text) {
  LineReader reader(text, "f.txt");
  std::vector<std::string> lines;
  std::string_view line;
  while (reader.next(line)) {
    lines.emplace_back(line);
    EXPECT_EQ(reader.line_number(), lines.size());
  }
  return lines;
}

TEST(LineReaderTest, SplitsLinesAndStripsCarriageReturnsAndTheByteOrderMark) {
  EXPECT_EQ(lines_of("\xEF\xBB\xBFone\r\ntwo\n\nlast"),
            (std::vector<std::string>{"one", "two", "", "last"}));
  EXPECT_TRUE(lines_of("").empty());
  EXPECT_EQ(lines_of("x\n"), (std::vector<std::string>{"x"}));
}

TEST(LineReaderTest, ReadsLongLines) {
  const std::string longer(100'000, 'a');
  const std::vector<std::string> lines = lines_of("b\n" + longer + "\nc\n" + longer);
  ASSERT_EQ(lines.size(), 4U);
  EXPECT_EQ(lines[1], longer);
  EXPECT_EQ(lines[2], "c");
  EXPECT_EQ(lines[3], longer);
}

TEST(LineReaderTest, RejectsALineOverOneMebibyte) {
  const std::string text = "ok\n" + std::string((1 << 20) + 1, 'x');
  LineReader reader(text, "big.bin");
  std::string_view line;
  ASSERT_TRUE(reader.next(line));
  try {
    reader.next(line);
    FAIL() << "expected an ImportError";
  } catch (const ImportError& error) {
    EXPECT_EQ(error.file(), "big.bin");
    EXPECT_EQ(error.line(), 2U);
    EXPECT_TRUE(testing::contains(error.reason(), "line longer than"));
  }
}

TEST(LineReaderTest, OpeningSaysWhyAFileCannotBeRead) {
  const auto dir = testing::test_dir();
  try {
    open_input_file((dir / "missing.txt").string());
    FAIL() << "expected an ImportError";
  } catch (const ImportError& error) {
    EXPECT_EQ(error.reason(), "cannot open: No such file or directory");
  }
  try {
    open_input_file(dir.string());
    FAIL() << "expected an ImportError";
  } catch (const ImportError& error) {
    EXPECT_EQ(error.reason(), "cannot open: Is a directory");
  }
}

TEST(LineReaderTest, ReadsAWholeFileAndSaysWhyItCannot) {
  const auto dir = testing::test_dir();
  std::string bytes(200'000, 'a');  // more than one read's block
  bytes[70'000] = '\0';
  bytes += "\r\nend";
  EXPECT_EQ(read_input_file(testing::write_file(dir / "big.txt", bytes)), bytes);
  EXPECT_EQ(read_input_file(testing::write_file(dir / "empty.txt", "")), "");
  try {
    read_input_file((dir / "missing.txt").string());
    FAIL() << "expected an ImportError";
  } catch (const ImportError& error) {
    EXPECT_EQ(error.file(), (dir / "missing.txt").string());
    EXPECT_EQ(error.reason(), "cannot open: No such file or directory");
  }
  EXPECT_THROW(read_input_file(dir.string()), ImportError);
}

TEST(LineReaderTest, ReadsTheHeadOfAFile) {
  const auto dir = testing::test_dir();
  std::string bytes(200'000, 'b');
  bytes[99'999] = 'x';
  const std::string path = testing::write_file(dir / "head.txt", bytes);
  EXPECT_EQ(read_input_head(path, 100'000), bytes.substr(0, 100'000));
  EXPECT_EQ(read_input_head(path, 1'000'000), bytes);
  EXPECT_THROW(read_input_head((dir / "missing.txt").string(), 10), ImportError);
}

}  // namespace
}  // namespace pedonav::formats
