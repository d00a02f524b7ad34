#pragma once

#include <cstddef>
#include <fstream>
#include <istream>
#include <string>
#include <string_view>
#include <vector>

namespace pedonav::formats {

// The physical lines of a text stream, numbered from 1, read through the stream's buffer in
// blocks. A line is returned without its '\n' and a trailing '\r'; a UTF-8 byte order mark at the
// start of line 1 is removed. Throws ImportError (naming the file and line) for a line longer than
// 1 MiB, which keeps a binary file from exhausting memory, and for a read error (a directory, an
// I/O error). The view returned by next() is valid until the next call.
class LineReader {
 public:
  LineReader(std::istream& in, std::string file);

  bool next(std::string_view& line);
  std::size_t line_number() const { return number_; }  // of the line last returned

 private:
  bool fill();

  std::streambuf* buffer_;
  std::string file_;
  std::vector<char> block_;
  std::size_t begin_ = 0;  // unread part of block_: [begin_, end_)
  std::size_t end_ = 0;
  std::string line_;  // a line that spans blocks
  std::size_t number_ = 0;
};

// Opens a file for reading in binary mode; throws ImportError saying why it cannot (missing, a
// directory, no permission).
std::ifstream open_input_file(const std::string& path);

}  // namespace pedonav::formats
