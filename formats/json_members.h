#pragma once

#include <charconv>
#include <concepts>
#include <cstddef>
#include <string>
#include <string_view>

namespace pedonav::formats {

// JSON written straight into a string, the same bytes as nlohmann's dump() of the document: for
// the bodies written once per batch, where building the document was the cost (the stored session
// result, the acknowledgement). Integers in full; doubles by nlohmann's own shortest round-trip
// formatter (an integral double keeps its ".0"); NaN and ±∞ as null.
void append_json_number(std::string& out, double value);
template <std::integral Integer>
requires(!std::same_as<Integer, bool>)  // nlohmann writes true and false
    void append_json_number(std::string& out, Integer value) {
  char text[24];
  const auto [end, error] = std::to_chars(text, text + sizeof text, value);
  out.append(text, error == std::errc() ? end : text);
}

// The members of one object, `"key":value`, a comma before all but the first; `{` when made, `}`
// when destroyed. Keys are given in nlohmann's order (its objects are std::maps: bytewise
// ascending) and are never escaped: they are the API's own field names.
class JsonMembers {
 public:
  explicit JsonMembers(std::string& out) : out_(out) { out_ += '{'; }
  ~JsonMembers() { out_ += '}'; }
  JsonMembers(const JsonMembers&) = delete;
  JsonMembers& operator=(const JsonMembers&) = delete;

  // Writes `"name":` and returns the string, for the caller to write the value.
  std::string& key(std::string_view name) {
    if (!first_) out_ += ',';
    first_ = false;
    out_ += '"';
    out_ += name;
    out_ += "\":";
    return out_;
  }
  template <typename Number>
  void number(std::string_view name, Number value) {
    append_json_number(key(name), value);
  }
  void boolean(std::string_view name, bool value) { key(name) += value ? "true" : "false"; }

 private:
  std::string& out_;
  bool first_ = true;
};

// `{`, the members `write` adds through a JsonMembers, `}`, in a string given `reserve_bytes`.
template <typename WriteMembers>
std::string json_object_text(std::size_t reserve_bytes, WriteMembers&& write) {
  std::string out;
  out.reserve(reserve_bytes);
  {
    JsonMembers members(out);  // writes the `}` as it goes, before `out` is returned
    write(members);
  }
  return out;
}

// [n,n,…]
template <std::integral Integer, typename Range>
void append_json_numbers(std::string& out, const Range& numbers) {
  out += '[';
  bool first = true;
  for (const Integer n : numbers) {
    if (!first) out += ',';
    first = false;
    append_json_number(out, n);
  }
  out += ']';
}

}  // namespace pedonav::formats
