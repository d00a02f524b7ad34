#include "formats/utf8.h"

#include <cstdint>

namespace pedonav::formats {

bool is_valid_utf8(std::string_view text) {
  std::size_t i = 0;
  while (i < text.size()) {
    const auto lead = static_cast<std::uint8_t>(text[i]);
    if (lead < 0x80) {
      ++i;
      continue;
    }
    // The sequence length and the range of the second byte (which rules out overlong forms,
    // surrogates and code points above U+10FFFF), as in RFC 3629 §4.
    std::size_t length = 0;
    std::uint8_t low = 0x80;
    std::uint8_t high = 0xBF;
    if (lead >= 0xC2 && lead <= 0xDF) {
      length = 2;
    } else if (lead >= 0xE0 && lead <= 0xEF) {
      length = 3;
      if (lead == 0xE0) low = 0xA0;
      if (lead == 0xED) high = 0x9F;
    } else if (lead >= 0xF0 && lead <= 0xF4) {
      length = 4;
      if (lead == 0xF0) low = 0x90;
      if (lead == 0xF4) high = 0x8F;
    } else {
      return false;
    }
    if (text.size() - i < length) return false;
    for (std::size_t k = 1; k < length; ++k) {
      const auto byte = static_cast<std::uint8_t>(text[i + k]);
      if (byte < (k == 1 ? low : 0x80) || byte > (k == 1 ? high : 0xBF)) return false;
    }
    i += length;
  }
  return true;
}

std::string to_json_text(const nlohmann::json& document, int indent) {
  return document.dump(indent, ' ', false, nlohmann::json::error_handler_t::replace);
}

std::string malformed_json_text(const nlohmann::json::exception& error, std::string_view encoding) {
  const std::string_view what = error.what();
  const std::size_t tag_end = what.starts_with("[json.exception.") ? what.find("] ") : what.npos;
  return "malformed " + std::string(encoding) + ": " +
         std::string(tag_end == what.npos ? what : what.substr(tag_end + 2));
}

}  // namespace pedonav::formats
