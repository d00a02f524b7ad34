#include "formats/line_reader.h"

#include <algorithm>
#include <cerrno>
#include <filesystem>
#include <ios>
#include <system_error>
#include <utility>

#include "formats/import_error.h"

namespace pedonav::formats {
namespace {

constexpr std::size_t kBlockBytes = std::size_t{1} << 16;
// A sample line is well under 1 KB; the bound keeps a binary file from exhausting memory.
constexpr std::size_t kMaxLineBytes = std::size_t{1} << 20;

}  // namespace

LineReader::LineReader(std::istream& in, std::string file)
    : buffer_(in.rdbuf()), file_(std::move(file)), block_(kBlockBytes) {}

bool LineReader::fill() {
  if (buffer_ == nullptr) return false;
  std::streamsize count = 0;
  try {
    count = buffer_->sgetn(block_.data(), static_cast<std::streamsize>(block_.size()));
  } catch (const std::ios_base::failure& error) {
    // libstdc++'s filebuf throws on a failed read (a directory, an I/O error).
    throw ImportError(file_, number_ + 1, std::string("read error: ") + error.what());
  }
  begin_ = 0;
  end_ = count > 0 ? static_cast<std::size_t>(count) : 0;
  return end_ > 0;
}

bool LineReader::next(std::string_view& line) {
  line_.clear();
  bool partial = false;  // line_ holds the start of a line that continues in the next block
  while (true) {
    if (begin_ == end_ && !fill()) {
      if (!partial) return false;
      line = line_;  // the last line, without a '\n'
      break;
    }
    const char* const start = block_.data() + begin_;
    const char* const stop = block_.data() + end_;
    const char* const newline = std::find(start, stop, '\n');
    const auto length = static_cast<std::size_t>(newline - start);
    if (line_.size() + length > kMaxLineBytes) {
      throw ImportError(file_, number_ + 1,
                        "line longer than " + std::to_string(kMaxLineBytes) +
                            " bytes; expected one record per line (is this a text file?)");
    }
    if (newline != stop) {
      if (partial) {
        line_.append(start, length);
        line = line_;
      } else {
        line = std::string_view(start, length);
      }
      begin_ += length + 1;
      break;
    }
    line_.append(start, length);
    partial = true;
    begin_ = end_;
  }
  ++number_;
  if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
  if (number_ == 1 && line.starts_with("\xEF\xBB\xBF")) line.remove_prefix(3);
  return true;
}

std::ifstream open_input_file(const std::string& path) {
  std::error_code ignored;
  if (std::filesystem::is_directory(path, ignored)) {
    throw ImportError(path, 0, "cannot open: " + std::generic_category().message(EISDIR));
  }
  errno = 0;
  std::ifstream in(path, std::ios::binary);
  if (!in.is_open()) {
    const int error = errno;
    throw ImportError(path, 0,
                      "cannot open: " + (error != 0 ? std::generic_category().message(error)
                                                    : std::string("unknown error")));
  }
  return in;
}

}  // namespace pedonav::formats
