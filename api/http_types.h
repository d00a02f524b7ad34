#pragma once

#include <functional>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace pedonav::api {

// A multipart/form-data part as the server adapter read it (after inflating), in memory: the
// importers read its bytes as they are (formats/source.h), so an upload costs memory up to
// --max-upload-bytes and no temporary file.
struct UploadedFile {
  std::string content;
};

// Transport-neutral HTTP request, filled by the server adapter: handlers never see httplib.
struct Request {
  std::string method;
  std::string path;
  std::multimap<std::string, std::string> query;
  std::map<std::string, std::string> headers;  // names lower-cased
  std::string body;
  std::map<std::string, UploadedFile> files;  // multipart/form-data parts by field name
  std::string content_type;                   // without parameters, lower-cased
  std::vector<std::string> path_params;       // regex captures of the matched route
  std::string owner;                          // the authenticated key's id ("" without keys)

  std::optional<std::string> header(const std::string& lower_name) const;
  std::optional<std::string> query_param(const std::string& name) const;
};

// Adds a part to a request built in process (tests, the fuzz targets), as the server adapter
// would have.
void add_uploaded_file(Request& request, const std::string& name, std::string_view content);

// Writes one chunk of a streamed body; false when the client has gone. An empty chunk writes
// nothing and only asks whether the client is still there (as far as the transport can tell).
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
