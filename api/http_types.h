#pragma once

#include <functional>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace pedonav::api {

// Transport-neutral HTTP request, filled by the server adapter: handlers never see httplib.
struct Request {
  std::string method;
  std::string path;
  std::multimap<std::string, std::string> query;
  std::map<std::string, std::string> headers;  // names lower-cased
  std::string body;
  std::map<std::string, std::string> files;  // multipart/form-data parts by field name
  std::string content_type;                  // without parameters, lower-cased
  std::vector<std::string> path_params;      // regex captures of the matched route
  std::string owner;                         // the authenticated key's id ("" without keys)

  std::optional<std::string> header(const std::string& lower_name) const;
  std::optional<std::string> query_param(const std::string& name) const;
};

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

  static Response json(int status, const std::string& body);
};

}  // namespace pedonav::api
