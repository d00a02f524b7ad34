#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>

#include "api/http_types.h"

namespace pedonav::api {

// What every handler does with a request and its answer: query parameters, JSON bodies of the
// right media type, JSON responses.

// The query parameter `name` as an integer 0..max, `fallback` when absent; ApiError 400 otherwise.
std::uint64_t query_uint(const Request& request, const std::string& name, std::uint64_t fallback,
                         std::uint64_t max);

// A page size: the query parameter `limit`, 1..max (ApiError 400 otherwise, 0 included: a page
// that can hold nothing would report more forever), `fallback` when absent.
std::size_t query_limit(const Request& request, std::size_t fallback, std::size_t max);

// JSON endpoints take only application/json (or an application/...+json type): ApiError 415.
void require_json(const Request& request);

// The body as JSON, required (ApiError 400 when empty) or optional (an empty body is {}); nested
// deeper than formats::kMaxJsonDepth, a FieldError (422) at the first level beyond.
nlohmann::json parse_body(const Request& request);
nlohmann::json parse_optional_body(const Request& request);

// `body` as application/json, invalid UTF-8 replaced; `session_id` goes to the access log.
Response json_response(int status, const nlohmann::json& body, const std::string& session_id = "");

}  // namespace pedonav::api
