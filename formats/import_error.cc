#include "formats/import_error.h"

#include <utility>

namespace pedonav::formats {
namespace {

std::string format_message(const std::string& file, std::size_t line, const std::string& reason) {
  if (line == 0) return file + ": " + reason;
  return file + ":" + std::to_string(line) + ": " + reason;
}

}  // namespace

ImportError::ImportError(std::string file, std::size_t line, std::string reason)
    : std::runtime_error(format_message(file, line, reason)),
      file_(std::move(file)),
      line_(line),
      reason_(std::move(reason)) {}

}  // namespace pedonav::formats
