#include "formats/json_depth.h"

#include <vector>

#include "formats/field_error.h"

namespace pedonav::formats {
namespace {

using nlohmann::json;

// RFC 6901: '~' and '/' inside a key are written ~0 and ~1.
std::string pointer_token(std::string_view key) {
  std::string token;
  for (const char c : key) {
    if (c == '~') {
      token += "~0";
    } else if (c == '/') {
      token += "~1";
    } else {
      token += c;
    }
  }
  return token;
}

FieldError too_deep(const std::string& pointer, std::size_t max_depth) {
  return FieldError(pointer, "nested deeper than " + std::to_string(max_depth) + " levels");
}

// Where the parser is: one entry per open container, with the key or index of its current member.
class ParsePath {
 public:
  // A member of the innermost container begins (a value, or a container opening).
  void member() {
    if (!open_.empty() && open_.back().is_array) ++open_.back().count;
  }
  void key(const std::string& name) { open_.back().key = name; }
  void open(bool is_array) { open_.push_back({is_array, 0, ""}); }
  void close() { open_.pop_back(); }
  std::string pointer() const {
    std::string text;
    for (const Container& container : open_) {
      text += '/';
      text +=
          container.is_array ? std::to_string(container.count - 1) : pointer_token(container.key);
    }
    return text;
  }

 private:
  struct Container {
    bool is_array = false;
    std::size_t count = 0;  // arrays: members begun so far
    std::string key;        // objects: the current member's
  };
  std::vector<Container> open_;
};

}  // namespace

json parse_json_within_depth(std::string_view text, std::size_t max_depth) {
  ParsePath path;
  // `depth` is the number of containers open around the event's value.
  const json::parser_callback_t check = [&path, max_depth](int depth, json::parse_event_t event,
                                                           json& parsed) {
    switch (event) {
      case json::parse_event_t::object_start:
      case json::parse_event_t::array_start:
        path.member();
        if (static_cast<std::size_t>(depth) >= max_depth) throw too_deep(path.pointer(), max_depth);
        path.open(event == json::parse_event_t::array_start);
        break;
      case json::parse_event_t::object_end:
      case json::parse_event_t::array_end:
        path.close();
        break;
      case json::parse_event_t::key:
        path.key(parsed.get_ref<const std::string&>());
        break;
      case json::parse_event_t::value:
        path.member();
        break;
    }
    return true;
  };
  return json::parse(text, check);
}

void check_json_depth(const json& value, const std::string& pointer, std::size_t max_depth) {
  struct Pending {
    const json* value;
    std::size_t depth;
    std::string pointer;
  };
  std::vector<Pending> pending = {{&value, 1, pointer}};
  while (!pending.empty()) {
    Pending next = std::move(pending.back());
    pending.pop_back();
    if (!next.value->is_structured()) continue;
    if (next.depth > max_depth) throw too_deep(next.pointer, max_depth);
    if (next.value->is_object()) {
      for (const auto& [key, member] : next.value->items()) {
        pending.push_back({&member, next.depth + 1, next.pointer + "/" + pointer_token(key)});
      }
    } else {
      for (std::size_t i = 0; i < next.value->size(); ++i) {
        pending.push_back(
            {&(*next.value)[i], next.depth + 1, next.pointer + "/" + std::to_string(i)});
      }
    }
  }
}

}  // namespace pedonav::formats
