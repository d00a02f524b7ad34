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
// A sample line is well under 1 KB; the bound keeps a binary file from being read as one record.
constexpr std::size_t kMaxLineBytes = std::size_t{1} << 20;
constexpr std::size_t kMaxFileBytes = std::size_t{1} << 30;

}  // namespace

LineReader::LineReader(std::string_view text, std::string file)
    : rest_(text), file_(std::move(file)) {}

bool LineReader::next(std::string_view& line) {
  if (rest_.empty()) return false;
  const std::size_t newline = rest_.find('\n');
  const std::size_t length = std::min(newline, rest_.size());
  if (length > kMaxLineBytes) {
    throw ImportError(file_, number_ + 1,
                      "line longer than " + std::to_string(kMaxLineBytes) +
                          " bytes; expected one record per line (is this a text file?)");
  }
  line = rest_.substr(0, length);
  rest_.remove_prefix(newline == std::string_view::npos ? length : length + 1);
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

namespace {

// Up to `max_bytes` of a file from its start (all of it when shorter).
std::string read_at_most(const std::string& path, std::size_t max_bytes) {
  std::ifstream in = open_input_file(path);
  std::string content;
  std::error_code unknown;  // a pipe has no size: read it all the same
  if (const std::uintmax_t size = std::filesystem::file_size(path, unknown); !unknown) {
    content.reserve(static_cast<std::size_t>(std::min<std::uintmax_t>(size, max_bytes)) + 1);
  }
  std::streamsize count = 0;
  do {
    const std::size_t at = content.size();
    // Within the room reserved for the file's size (one byte more, to see its end) while it lasts:
    // a block past it would double the string.
    const std::size_t room = content.capacity() > at ? content.capacity() - at : kBlockBytes;
    const std::size_t block = std::min({kBlockBytes, room, max_bytes - at});
    content.resize(at + block);
    try {
      count = in.rdbuf()->sgetn(content.data() + at, static_cast<std::streamsize>(block));
    } catch (const std::ios_base::failure& error) {
      // libstdc++'s filebuf throws on a failed read (an I/O error).
      throw ImportError(path, 0, std::string("read error: ") + error.what());
    }
    content.resize(at + static_cast<std::size_t>(std::max<std::streamsize>(count, 0)));
  } while (count > 0 && content.size() < max_bytes);
  return content;
}

}  // namespace

std::string read_input_file(const std::string& path) {
  std::string content = read_at_most(path, kMaxFileBytes + 1);
  if (content.size() > kMaxFileBytes) {
    throw ImportError(path, 0, "larger than 1 GiB; expected a sensor recording");
  }
  return content;
}

std::string read_input_head(const std::string& path, std::size_t bytes) {
  return read_at_most(path, bytes);
}

}  // namespace pedonav::formats
