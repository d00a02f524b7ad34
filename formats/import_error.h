#pragma once

#include <cstddef>
#include <stdexcept>
#include <string>

namespace pedonav::formats {

// A file that cannot be turned into canonical samples. It names the file, the 1-based line where
// the problem is (0 when it concerns the whole file: unreadable, empty, no samples, unknown time
// unit) and a reason that says what was found and what was expected, so a user can fix the file
// or the options without reading our code. what() is "FILE:LINE: REASON" or "FILE: REASON".
class ImportError : public std::runtime_error {
 public:
  ImportError(std::string file, std::size_t line, std::string reason);

  const std::string& file() const noexcept { return file_; }
  std::size_t line() const noexcept { return line_; }
  const std::string& reason() const noexcept { return reason_; }

 private:
  std::string file_;
  std::size_t line_ = 0;
  std::string reason_;
};

}  // namespace pedonav::formats
