#pragma once

#include <stdexcept>
#include <string>

namespace pedonav::formats {

// A JSON document, or a value in it, that cannot be accepted. `pointer` is the RFC 6901 JSON
// pointer of the offending value ("/accelerometer/scale/2", empty for the whole document),
// `reason` what was expected. The kind says why, so the HTTP boundary can map it to a status
// without this layer knowing HTTP: not JSON at all, a value of the wrong shape, or too much of it.
class FieldError : public std::runtime_error {
 public:
  enum class Kind { kInvalid, kMalformed, kTooLarge };

  FieldError(std::string pointer, const std::string& reason, Kind kind = Kind::kInvalid)
      : std::runtime_error(pointer + ": " + reason),
        pointer_(std::move(pointer)),
        reason_(reason),
        kind_(kind) {}
  const std::string& pointer() const { return pointer_; }
  const std::string& reason() const { return reason_; }
  Kind kind() const { return kind_; }

 private:
  std::string pointer_;
  std::string reason_;
  Kind kind_;
};

}  // namespace pedonav::formats
