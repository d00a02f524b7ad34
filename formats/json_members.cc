#include "formats/json_members.h"

#include <array>
#include <cmath>
#include <nlohmann/json.hpp>

namespace pedonav::formats {

void append_json_number(std::string& out, double value) {
  if (!std::isfinite(value)) {
    out += "null";
    return;
  }
  // The function nlohmann's serializer writes a double with, into a buffer of its size.
  std::array<char, 64> text{};
  const char* end = nlohmann::detail::to_chars(text.data(), text.data() + text.size(), value);
  out.append(text.data(), static_cast<std::size_t>(end - text.data()));
}

}  // namespace pedonav::formats
