#include "api/http_types.h"

#include <utility>

namespace pedonav::api {

void add_uploaded_file(Request& request, const std::string& name, std::string_view content) {
  request.files[name] = {std::string(content)};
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
