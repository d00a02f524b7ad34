#include "api/handler_support.h"

#include <charconv>

#include "api/problem.h"
#include "formats/json_depth.h"
#include "formats/utf8.h"

namespace pedonav::api {

std::uint64_t query_uint(const Request& request, const std::string& name, std::uint64_t fallback,
                         std::uint64_t max) {
  const std::optional<std::string> text = request.query_param(name);
  if (!text) return fallback;
  std::uint64_t value = 0;
  const auto [end, error] = std::from_chars(text->data(), text->data() + text->size(), value);
  if (error != std::errc() || end != text->data() + text->size() || value > max) {
    throw bad_request("query parameter " + name + ": expected an integer from 0 to " +
                      std::to_string(max));
  }
  return value;
}

std::size_t query_limit(const Request& request, std::size_t fallback, std::size_t max) {
  const std::uint64_t limit = query_uint(request, "limit", fallback, max);
  if (limit == 0) {
    throw bad_request("query parameter limit: expected an integer from 1 to " +
                      std::to_string(max));
  }
  return limit;
}

// Every form a web page can post cross-site without a CORS preflight is text/plain,
// form-urlencoded or multipart, so a page a user opens cannot write to a pedonav that runs without
// keys on their machine. A request without a body needs no Content-Type (`curl -X POST URL`).
void require_json(const Request& request) {
  const std::string& type = request.content_type;
  if (type.empty() && request.body.empty()) return;
  if (type == "application/json" || (type.starts_with("application/") && type.ends_with("+json"))) {
    return;
  }
  throw ApiError(415, "Unsupported Media Type",
                 "send the body as Content-Type: application/json" +
                     (type.empty() ? std::string(" (none was given)") : " (got " + type + ")"));
}

nlohmann::json parse_body(const Request& request) {
  require_json(request);
  if (request.body.empty()) throw bad_request("expected a JSON body");
  return formats::parse_json_within_depth(request.body);
}

// Creating a session needs no fields: an empty body means all defaults.
nlohmann::json parse_optional_body(const Request& request) {
  require_json(request);
  return request.body.empty() ? nlohmann::json::object() : parse_body(request);
}

Response json_response(int status, const nlohmann::json& body, const std::string& session_id) {
  Response response = Response::json(status, formats::to_json_text(body));
  response.session_id = session_id;
  return response;
}

}  // namespace pedonav::api
