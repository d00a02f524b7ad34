#include "api/http_types.h"

#include <unistd.h>

#include <atomic>
#include <fstream>
#include <utility>

namespace pedonav::api {

SpoolFolder::SpoolFolder() {
  static std::atomic<std::uint64_t> counter = 0;
  path_ = std::filesystem::temp_directory_path() /
          ("pedonav-upload-" + std::to_string(getpid()) + "-" + std::to_string(counter++));
  std::filesystem::create_directories(path_);
}

SpoolFolder::~SpoolFolder() {
  std::error_code error;
  std::filesystem::remove_all(path_, error);
}

std::filesystem::path SpoolFolder::next_file() {
  return path_ / ("part-" + std::to_string(files_++));
}

void add_uploaded_file(Request& request, const std::string& name, std::string_view content) {
  if (!request.spool) request.spool = std::make_shared<SpoolFolder>();
  UploadedFile& file = request.files[name];
  file = {request.spool->next_file(), content.size()};
  std::ofstream(file.path, std::ios::binary)
      .write(content.data(), static_cast<std::streamsize>(content.size()));
}

std::optional<std::string> Request::header(const std::string& lower_name) const {
  const auto it = headers.find(lower_name);
  if (it == headers.end()) return std::nullopt;
  return it->second;
}

std::optional<std::string> Request::query_param(const std::string& name) const {
  const auto it = query.find(name);
  if (it == query.end()) return std::nullopt;
  return it->second;
}

Response Response::json(int status, std::string body) {
  Response response;
  response.status = status;
  response.body = std::move(body);
  return response;
}

}  // namespace pedonav::api
