#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace pedonav::api {

// The API keys a server accepts, each with the id that owns the sessions it creates. Text form:
// one "id:key" (or bare "key", id = "key<N>") per line or comma-separated; '#' starts a comment.
// Keys are compared in constant time so that response timing does not reveal a prefix.
class ApiKeys {
 public:
  struct Entry {
    std::string id;
    std::string key;
  };

  // Throws std::invalid_argument naming the line of a malformed entry or a repeated id or key.
  static ApiKeys parse(std::string_view text);

  bool empty() const { return entries_.empty(); }
  std::size_t size() const { return entries_.size(); }
  // The owner id for an "Authorization: Bearer KEY" token, if the key is known.
  std::optional<std::string> owner_for(std::string_view key) const;

 private:
  std::vector<Entry> entries_;
};

// Equal strings, in a time that depends on the lengths only, never on where the first difference
// is (keys, tickets).
bool equal_constant_time(std::string_view expected, std::string_view given);

}  // namespace pedonav::api
