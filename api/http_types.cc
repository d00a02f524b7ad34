#include "api/http_types.h"

namespace pedonav::api {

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

Response Response::json(int status, const std::string& body) {
  Response response;
  response.status = status;
  response.body = body;
  return response;
}

}  // namespace pedonav::api
