#pragma once

#include <cstddef>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

namespace pedonav::formats {

// How deeply a client's JSON document may nest. No document of the API nests more than five
// levels. nlohmann parses without recursion, but its operations on a parsed document (merge_patch,
// dump, copy, comparison) take a stack frame per level: a merge patch nested 50,000 deep
// overflowed a worker thread's 8 MiB stack and killed the server.
constexpr std::size_t kMaxJsonDepth = 64;

// nlohmann::json::parse(text), refusing while it parses a document nested deeper than
// `max_depth` (the top-level value is level 1): FieldError (kInvalid) with the pointer of the
// first container beyond it. Text that is not JSON throws nlohmann's parse_error, as parse() does.
nlohmann::json parse_json_within_depth(std::string_view text,
                                       std::size_t max_depth = kMaxJsonDepth);

// The same bound on a document already parsed (`value` is level 1; its pointer is `pointer`),
// checked without recursion: FieldError (kInvalid) at the first container beyond `max_depth`.
void check_json_depth(const nlohmann::json& value, const std::string& pointer,
                      std::size_t max_depth = kMaxJsonDepth);

}  // namespace pedonav::formats
