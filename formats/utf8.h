#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

namespace pedonav::formats {

// Text from a client is untrusted bytes. True when `text` is well-formed UTF-8 (RFC 3629: no
// overlong forms, no surrogates, nothing above U+10FFFF).
bool is_valid_utf8(std::string_view text);

// Serialises a document for a response or a log line. A string that is not UTF-8 (an import note
// quoting a file's bytes, say) has its bad bytes replaced by U+FFFD instead of throwing.
std::string to_json_text(const nlohmann::json& document, int indent = -1);

// "malformed JSON: parse error at line 1, column 37: ...": nlohmann's message for a client,
// without the library's "[json.exception.parse_error.101]" tag. `encoding` names what was read
// ("JSON", "MessagePack", "CBOR").
std::string malformed_json_text(const nlohmann::json::exception& error,
                                std::string_view encoding = "JSON");

}  // namespace pedonav::formats
