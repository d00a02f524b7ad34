#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace pedonav::api {

// A folder for one request's uploaded parts (under the system's temporary directory), removed
// with everything in it when the last request holding it is gone.
class SpoolFolder {
 public:
  SpoolFolder();
  ~SpoolFolder();
  SpoolFolder(const SpoolFolder&) = delete;
  SpoolFolder& operator=(const SpoolFolder&) = delete;

  // A new file name in the folder, for the next part; the caller creates the file.
  std::filesystem::path next_file();

 private:
  std::filesystem::path path_;
  int files_ = 0;
};

// A multipart/form-data part as the server adapter spooled it while it arrived (after inflating):
// a file of its own, so that an upload costs disk up to --max-upload-bytes, not memory.
struct UploadedFile {
  std::filesystem::path path;
  std::uint64_t size_bytes = 0;
};

// Transport-neutral HTTP request, filled by the server adapter: handlers never see httplib.
struct Request {
  std::string method;
  std::string path;
  std::multimap<std::string, std::string> query;
  std::map<std::string, std::string> headers;  // names lower-cased
  std::string body;
  std::map<std::string, UploadedFile> files;  // multipart/form-data parts by field name
  std::shared_ptr<SpoolFolder> spool;         // where `files` are, kept while the request lives
  std::string content_type;                   // without parameters, lower-cased
  std::vector<std::string> path_params;       // regex captures of the matched route
  std::string owner;                          // the authenticated key's id ("" without keys)

  std::optional<std::string> header(const std::string& lower_name) const;
  std::optional<std::string> query_param(const std::string& name) const;
};

// Adds a part to a request built in process (tests, the fuzz targets), spooled where the server
// adapter would have put it.
void add_uploaded_file(Request& request, const std::string& name, std::string_view content);

// Writes one chunk of a streamed body; false when the client has gone.
using StreamWriter = std::function<bool(std::string_view chunk)>;

struct Response {
  int status = 200;
  std::string content_type = "application/json";
  std::string body;
  std::vector<std::pair<std::string, std::string>> headers;
  // When set, the body is streamed (Server-Sent Events): called once, returns when done.
  std::function<void(const StreamWriter& write)> stream;
  std::string session_id;  // for the access log

  static Response json(int status, std::string body);
};

}  // namespace pedonav::api
