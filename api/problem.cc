#include "api/problem.h"

#include <nlohmann/json.hpp>

#include "formats/utf8.h"

namespace pedonav::api {

ApiError bad_request(const std::string& detail, const std::string& pointer) {
  return {400, "Bad Request", detail, pointer};
}

ApiError unprocessable(const std::string& detail, const std::string& pointer) {
  return {422, "Unprocessable Content", detail, pointer};
}

ApiError not_found(const std::string& detail) { return {404, "Not Found", detail}; }

ApiError conflict(const std::string& detail) { return {409, "Conflict", detail}; }

ApiError too_large(const std::string& detail, const std::string& pointer) {
  return {413, "Content Too Large", detail, pointer};
}

Response problem_response(int status, const std::string& title, const std::string& detail,
                          const std::string& pointer, const std::string& instance) {
  nlohmann::json body = {{"type", "about:blank"},
                         {"title", title},
                         {"status", status},
                         {"detail", detail},
                         {"instance", instance}};
  if (!pointer.empty()) body["pointer"] = pointer;
  Response response = Response::json(status, formats::to_json_text(body));
  response.content_type = "application/problem+json";
  return response;
}

}  // namespace pedonav::api
