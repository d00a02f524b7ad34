#pragma once

#include <stdexcept>
#include <string>

#include "api/http_types.h"

namespace pedonav::api {

// An error meant for the client, turned into an RFC 9457 problem+json response by the router.
// `pointer` is the RFC 6901 JSON pointer of the offending field, empty when none.
class ApiError : public std::runtime_error {
 public:
  ApiError(int status, std::string title, const std::string& detail, std::string pointer = "")
      : std::runtime_error(detail),
        status_(status),
        title_(std::move(title)),
        pointer_(std::move(pointer)) {}

  int status() const { return status_; }
  const std::string& title() const { return title_; }
  const std::string& pointer() const { return pointer_; }

 private:
  int status_;
  std::string title_;
  std::string pointer_;
};

ApiError bad_request(const std::string& detail, const std::string& pointer = "");
ApiError unprocessable(const std::string& detail, const std::string& pointer);
ApiError not_found(const std::string& detail);
ApiError conflict(const std::string& detail);
ApiError too_large(const std::string& detail, const std::string& pointer = "");

// {"type": "about:blank", "title", "status", "detail", "pointer"?, "instance"}.
Response problem_response(int status, const std::string& title, const std::string& detail,
                          const std::string& pointer, const std::string& instance);

}  // namespace pedonav::api
