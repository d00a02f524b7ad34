#pragma once

#include <stdexcept>
#include <string>

namespace pedonav::api {

// A value in a JSON document that cannot be accepted: `pointer` is its RFC 6901 JSON pointer
// ("/accelerometer/scale/2"), `reason` what was expected.
class FieldError : public std::runtime_error {
 public:
  FieldError(std::string pointer, const std::string& reason)
      : std::runtime_error(pointer + ": " + reason),
        pointer_(std::move(pointer)),
        reason_(reason) {}
  const std::string& pointer() const { return pointer_; }
  const std::string& reason() const { return reason_; }

 private:
  std::string pointer_;
  std::string reason_;
};

}  // namespace pedonav::api
