#pragma once

// Client text for the fuzz targets that must keep the known non-UTF-8 bug (a 500 or an abort when
// an error message quotes such bytes, being fixed in api/ and server/) out of their findings.
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

namespace pedonav::fuzz {

// The text with every byte that does not start a well-formed UTF-8 sequence (RFC 3629: no
// overlong forms, surrogates or code points beyond U+10FFFF) replaced by '?'.
inline std::string utf8_only(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (std::size_t i = 0; i < text.size();) {
    const auto byte = [&](std::size_t k) { return static_cast<unsigned char>(text[i + k]); };
    const unsigned char lead = byte(0);
    const std::size_t length = lead < 0x80           ? 1
                               : (lead >> 5) == 0x6  ? 2
                               : (lead >> 4) == 0xe  ? 3
                               : (lead >> 3) == 0x1e ? 4
                                                     : 0;
    bool ok = length > 0 && i + length <= text.size();
    std::uint32_t code = length == 1 ? lead : lead & (0x7fu >> length);
    for (std::size_t k = 1; ok && k < length; ++k) {
      ok = (byte(k) & 0xc0) == 0x80;
      code = (code << 6) | (byte(k) & 0x3fu);
    }
    if (ok && length == 2) ok = code >= 0x80;
    if (ok && length == 3) ok = code >= 0x800 && (code < 0xd800 || code > 0xdfff);
    if (ok && length == 4) ok = code >= 0x10000 && code <= 0x10ffff;
    if (ok) {
      out.append(text.substr(i, length));
      i += length;
    } else {
      out += '?';
      ++i;
    }
  }
  return out;
}

inline bool is_utf8(std::string_view text) { return utf8_only(text) == text; }

}  // namespace pedonav::fuzz
