#pragma once

#include <functional>
#include <optional>
#include <regex>
#include <string>
#include <vector>

#include "api/http_types.h"

namespace pedonav::api {

using Handler = std::function<Response(const Request&)>;

// A 400 for a request whose path or query is not UTF-8 (it would be echoed into problem+json and
// logs), nullopt otherwise. The router applies it first; the server applies it to static files.
std::optional<Response> malformed_target_response(const Request& request);
// Runs before a protected route's handler; may fill request.owner or throw ApiError (401).
using Authenticator = std::function<void(Request& request)>;

// Matches method + path against regex routes (cpp-httplib 0.11 has no :id parameters), fills the
// captures into path_params and is the one place where exceptions become problem+json responses:
// ApiError → its status; service::ServiceError → by kind (400, 404, 409, 422, 413, 503);
// formats::FieldError → by kind (422 invalid, 400 malformed, 413 too large) with the pointer; a
// JSON parse error → 400; storage::StoreError → 503; anything else → 500 without internal detail
// (logged to stderr).
class Router {
 public:
  // A pattern is literal text with at most one capture, "(regex)", that matches one path segment:
  // "/v1/sessions/([A-Za-z0-9_-]{1,64})/steps". The segment is never empty and never holds a '/';
  // the text around the capture is compared as it is, regex characters included.
  struct Route {
    std::string method;
    std::string pattern;
    std::string name;    // the pattern as a template ("/v1/sessions/{id}"), for metrics and logs
    std::string prefix;  // literal text before the capture (the whole pattern when it has none)
    std::string suffix;  // literal text after the capture
    std::optional<std::regex> segment;  // the capture's regex, matched against its segment alone
    Handler handler;
    bool is_public = false;       // no authentication (health, metrics, documentation)
    Authenticator authenticator;  // when set, instead of the router's (the event stream's tickets)
  };

  void set_authenticator(Authenticator authenticator) { authenticator_ = std::move(authenticator); }
  void add(const std::string& method, const std::string& pattern, Handler handler,
           bool is_public = false);
  // A route authenticated its own way: `authenticator` runs instead of the router's.
  void add(const std::string& method, const std::string& pattern, Handler handler,
           Authenticator authenticator);

  // `route_name` receives the matched route's name ("" when none matched).
  Response handle(Request request, std::string* route_name = nullptr) const;
  // The 401 the router's authenticator gives a request, from its headers alone, so that an upload
  // is refused before its body is read; nullopt when its key is good or the server has none.
  std::optional<Response> unauthorized(const Request& request) const;
  const std::vector<Route>& routes() const { return routes_; }

 private:
  std::vector<Route> routes_;
  Authenticator authenticator_;
};

}  // namespace pedonav::api
