#include "formats/export_files.h"

#include <algorithm>
#include <filesystem>
#include <system_error>
#include <utility>

#include "formats/import_error.h"
#include "formats/line_reader.h"
#include "formats/text_fields.h"

namespace pedonav::formats {
namespace {

namespace fs = std::filesystem;

constexpr std::uintmax_t kMaxFileBytes = std::uintmax_t{1} << 28;

}  // namespace

std::string_view base_name(std::string_view path) {
  const std::size_t slash = path.rfind('/');
  return slash == std::string_view::npos ? path : path.substr(slash + 1);
}

ExportFiles::ExportFiles(const Source& archive) : name_(archive.name) {
  if (!looks_like_zip(archive.bytes)) {
    throw ImportError(name_, 0, "neither a folder nor a ZIP archive; expected an app's export");
  }
  zip_.emplace(archive);
  for (const ZipArchive::Entry& entry : zip_->entries()) {
    if (std::count(entry.name.begin(), entry.name.end(), '/') <= 1) files_.push_back(entry.name);
  }
}

ExportFiles ExportFiles::folder(const std::string& path) {
  ExportFiles files;
  files.name_ = path;
  std::error_code error;
  for (fs::recursive_directory_iterator it(path, error), end; !error && it != end;
       it.increment(error)) {
    if (it->is_regular_file(error)) {
      files.files_.push_back(it->path().lexically_relative(path).generic_string());
    }
    if (it.depth() == 1) it.disable_recursion_pending();
  }
  if (error) throw ImportError(path, 0, "cannot list the folder: " + error.message());
  std::sort(files.files_.begin(), files.files_.end());
  return files;
}

std::optional<std::string> ExportFiles::find(std::string_view name) const {
  for (const std::string& file : files_) {
    if (iequals(base_name(file), name)) return file;
  }
  return std::nullopt;
}

std::string ExportFiles::read(const std::string& file) const {
  if (zip_) {
    for (const ZipArchive::Entry& entry : zip_->entries()) {
      if (entry.name == file) return zip_->read(entry);
    }
    throw ImportError(display_name(file), 0, "no such member in the archive");
  }
  const std::string full = display_name(file);
  std::error_code error;
  if (fs::file_size(full, error) > kMaxFileBytes && !error) {
    throw ImportError(full, 0, "larger than 256 MiB; expected a sensor export");
  }
  return read_input_file(full);
}

std::string ExportFiles::display_name(const std::string& file) const {
  if (zip_) return name_ + ":" + file;
  return (fs::path(name_) / file).string();
}

}  // namespace pedonav::formats
