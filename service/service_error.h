#pragma once

#include <stdexcept>
#include <string>

namespace pedonav::service {

// What the service refuses and why, in its own terms: the HTTP boundary (api/router.cc) maps each
// kind to a status in one place. `pointer` is the RFC 6901 JSON pointer of the offending field of
// the request body, empty when none.
class ServiceError : public std::runtime_error {
 public:
  enum class Kind {
    kBadRequest,     // the request cannot be read as asked (a malformed id or cursor)
    kNotFound,       // no such session or device profile for this owner
    kConflict,       // the session's state forbids it (ended, taken, already has batches)
    kUnprocessable,  // well-formed, but the data cannot give what was asked
    kTooLarge,       // beyond a limit of ServiceLimits
    kUnavailable,    // a transient failure: retrying the same request may succeed
  };

  ServiceError(Kind kind, const std::string& detail, std::string pointer = "")
      : std::runtime_error(detail), kind_(kind), pointer_(std::move(pointer)) {}

  Kind kind() const { return kind_; }
  const std::string& pointer() const { return pointer_; }

 private:
  Kind kind_;
  std::string pointer_;
};

inline ServiceError bad_request(const std::string& detail) {
  return {ServiceError::Kind::kBadRequest, detail};
}
inline ServiceError not_found(const std::string& detail) {
  return {ServiceError::Kind::kNotFound, detail};
}
inline ServiceError conflict(const std::string& detail) {
  return {ServiceError::Kind::kConflict, detail};
}
inline ServiceError unprocessable(const std::string& detail, const std::string& pointer) {
  return {ServiceError::Kind::kUnprocessable, detail, pointer};
}
inline ServiceError too_large(const std::string& detail) {
  return {ServiceError::Kind::kTooLarge, detail};
}
inline ServiceError unavailable(const std::string& detail) {
  return {ServiceError::Kind::kUnavailable, detail};
}

}  // namespace pedonav::service
