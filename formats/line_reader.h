#pragma once

#include <cstddef>
#include <fstream>
#include <string>
#include <string_view>

namespace pedonav::formats {

// The physical lines of a text, numbered from 1. A line is returned without its '\n' and a
// trailing '\r'; a UTF-8 byte order mark at the start of line 1 is removed. Throws ImportError
// (naming the file and line) for a line longer than 1 MiB, which keeps a binary file from being
// taken for one huge record. The views returned by next() point into the text.
class LineReader {
 public:
  LineReader(std::string_view text, std::string file);

  bool next(std::string_view& line);
  std::size_t line_number() const { return number_; }  // of the line last returned

 private:
  std::string_view rest_;  // not yet returned
  std::string file_;
  std::size_t number_ = 0;
};

// Opens a file for reading in binary mode; throws ImportError saying why it cannot (missing, a
// directory, no permission).
std::ifstream open_input_file(const std::string& path);

// The whole content of a file, for the importers that read bytes (formats/source.h); throws
// ImportError naming the path when it cannot be opened (as open_input_file), cannot be read or
// holds more than 1 GiB (no recording does; the bound keeps a wrong path from exhausting memory).
std::string read_input_file(const std::string& path);
// The first `bytes` of a file (all of it when shorter), to tell its format; errors as above.
std::string read_input_head(const std::string& path, std::size_t bytes);

}  // namespace pedonav::formats
