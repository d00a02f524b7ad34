#include "api/router.h"

#include <cstdio>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string_view>

#include "api/problem.h"
#include "formats/field_error.h"
#include "formats/utf8.h"
#include "service/service_error.h"
#include "storage/store.h"

namespace pedonav::api {
namespace {

Response internal_error(const Request& request, const std::exception& error) {
  std::fprintf(stderr, "internal error on %s %s: %s\n", request.method.c_str(),
               request.path.c_str(), error.what());
  return problem_response(500, "Internal Server Error", "internal error", "", request.path);
}

Response unavailable(const Request& request, const std::string& detail) {
  Response response = problem_response(503, "Service Unavailable", detail, "", request.path);
  response.headers.emplace_back("Retry-After", "1");
  return response;
}

// The one map from the layers' errors to HTTP: the service's refusals by kind, a JSON document's
// faults by kind.
Response api_error_response(const Request& request, const ApiError& error) {
  Response response =
      problem_response(error.status(), error.title(), error.what(), error.pointer(), request.path);
  if (error.status() == 401) response.headers.emplace_back("WWW-Authenticate", "Bearer");
  return response;
}

Response service_problem(const Request& request, const service::ServiceError& error) {
  using Kind = service::ServiceError::Kind;
  switch (error.kind()) {
    case Kind::kBadRequest:
      return problem_response(400, "Bad Request", error.what(), error.pointer(), request.path);
    case Kind::kNotFound:
      return problem_response(404, "Not Found", error.what(), error.pointer(), request.path);
    case Kind::kConflict:
      return problem_response(409, "Conflict", error.what(), error.pointer(), request.path);
    case Kind::kUnprocessable:
      return problem_response(422, "Unprocessable Content", error.what(), error.pointer(),
                              request.path);
    case Kind::kTooLarge:
      return problem_response(413, "Content Too Large", error.what(), error.pointer(),
                              request.path);
    case Kind::kUnavailable:
      std::fprintf(stderr, "unavailable on %s %s: %s\n", request.method.c_str(),
                   request.path.c_str(), error.what());
      return unavailable(request, std::string(error.what()) + "; retry later");
  }
  return internal_error(request, error);
}

Response field_problem(const Request& request, const formats::FieldError& error) {
  using Kind = formats::FieldError::Kind;
  switch (error.kind()) {
    case Kind::kMalformed:
      return problem_response(400, "Bad Request", error.reason(), error.pointer(), request.path);
    case Kind::kTooLarge:
      return problem_response(413, "Content Too Large", error.reason(), error.pointer(),
                              request.path);
    case Kind::kInvalid:
      break;
  }
  return problem_response(422, "Unprocessable Content", error.reason(), error.pointer(),
                          request.path);
}

// Whether `path` is the route's literal text, or its prefix, a segment its capture matches and its
// suffix (then `segment` is that segment). std::regex is slow, so it runs only on the segment of a
// path whose literal parts fit.
bool matches(const Router::Route& route, std::string_view path, std::string_view& segment) {
  if (!route.segment) return path == route.prefix;
  if (path.size() <= route.prefix.size() + route.suffix.size() || !path.starts_with(route.prefix) ||
      !path.ends_with(route.suffix)) {
    return false;
  }
  segment =
      path.substr(route.prefix.size(), path.size() - route.prefix.size() - route.suffix.size());
  return segment.find('/') == std::string_view::npos &&
         std::regex_match(segment.begin(), segment.end(), *route.segment);
}

}  // namespace

void Router::add(const std::string& method, const std::string& pattern, Handler handler,
                 bool is_public) {
  const std::size_t open = pattern.find('(');
  const std::size_t close = pattern.rfind(')');
  if (open == std::string::npos) {
    routes_.push_back({method, pattern, pattern, pattern, "", std::nullopt, std::move(handler),
                       is_public, nullptr});
    return;
  }
  if (close == std::string::npos || close < open || pattern.find('(', open + 1) < close) {
    throw std::invalid_argument("route " + pattern + ": one capture, not nested, is supported");
  }
  const std::string prefix = pattern.substr(0, open);
  const std::string suffix = pattern.substr(close + 1);
  routes_.push_back({method, pattern, prefix + "{id}" + suffix, prefix, suffix,
                     std::regex(pattern.substr(open + 1, close - open - 1)), std::move(handler),
                     is_public, nullptr});
}

void Router::add(const std::string& method, const std::string& pattern, Handler handler,
                 Authenticator authenticator) {
  add(method, pattern, std::move(handler));
  routes_.back().authenticator = std::move(authenticator);
}

std::optional<Response> malformed_target_response(const Request& request) {
  bool valid = formats::is_valid_utf8(request.path);
  for (const auto& [name, value] : request.query) {
    valid = valid && formats::is_valid_utf8(name) && formats::is_valid_utf8(value);
  }
  if (valid) return std::nullopt;
  return problem_response(400, "Bad Request",
                          "the request target (path or query) is not valid UTF-8", "", "");
}

std::optional<Response> Router::unauthorized(const Request& request) const {
  if (!authenticator_) return std::nullopt;
  Request copy = request;
  try {
    authenticator_(copy);
    return std::nullopt;
  } catch (const ApiError& error) {
    return api_error_response(request, error);
  }
}

Response Router::handle(Request request, std::string* route_name) const {
  if (route_name != nullptr) route_name->clear();
  if (std::optional<Response> malformed = malformed_target_response(request)) return *malformed;
  const Route* matched = nullptr;
  std::string_view capture;
  std::string allowed;
  for (const Route& route : routes_) {
    std::string_view segment;
    if (!matches(route, request.path, segment)) continue;
    if (route.method != request.method) {
      allowed += (allowed.empty() ? "" : ", ") + route.method;
      continue;
    }
    matched = &route;
    capture = segment;
    break;
  }
  if (route_name != nullptr) *route_name = matched != nullptr ? matched->name : "";
  if (matched == nullptr) {
    if (!allowed.empty()) {
      Response response = problem_response(
          405, "Method Not Allowed", request.method + " is not supported here; use " + allowed, "",
          request.path);
      response.headers.emplace_back("Allow", allowed);
      return response;
    }
    return problem_response(404, "Not Found", "no resource at " + request.path, "", request.path);
  }
  if (matched->segment) request.path_params.emplace_back(capture);

  try {
    const Authenticator& authenticate =
        matched->authenticator ? matched->authenticator : authenticator_;
    if (!matched->is_public && authenticate) authenticate(request);
    return matched->handler(request);
  } catch (const ApiError& error) {
    return api_error_response(request, error);
  } catch (const service::ServiceError& error) {
    return service_problem(request, error);
  } catch (const formats::FieldError& error) {
    return field_problem(request, error);
  } catch (const nlohmann::json::parse_error& error) {
    return problem_response(400, "Bad Request", formats::malformed_json_text(error), "",
                            request.path);
  } catch (const nlohmann::json::out_of_range& error) {
    constexpr int kNumberOverflow = 406;  // a number literal beyond double range, while parsing
    if (error.id != kNumberOverflow) return internal_error(request, error);
    return problem_response(400, "Bad Request", formats::malformed_json_text(error), "",
                            request.path);
  } catch (const storage::StoreError& error) {
    std::fprintf(stderr, "storage error on %s %s: %s\n", request.method.c_str(),
                 request.path.c_str(), error.what());
    return unavailable(request, "storage is unavailable; retry later");
  } catch (const std::exception& error) {
    return internal_error(request, error);
  }
}

}  // namespace pedonav::api
