#include "api/api_keys.h"

#include <algorithm>
#include <stdexcept>

namespace pedonav::api {
namespace {

std::string_view trim(std::string_view text) {
  const auto first = text.find_first_not_of(" \t\r\n");
  if (first == std::string_view::npos) return {};
  const auto last = text.find_last_not_of(" \t\r\n");
  return text.substr(first, last - first + 1);
}

}  // namespace

// Time depends on the lengths only, never on where the first difference is.
bool equal_constant_time(std::string_view expected, std::string_view given) {
  unsigned difference = expected.size() == given.size() ? 0u : 1u;
  const std::size_t n = std::min(expected.size(), given.size());
  for (std::size_t i = 0; i < n; ++i) {
    difference |= static_cast<unsigned>(static_cast<unsigned char>(expected[i]) ^
                                        static_cast<unsigned char>(given[i]));
  }
  return difference == 0;
}

ApiKeys ApiKeys::parse(std::string_view text) {
  ApiKeys keys;
  std::size_t line_number = 0;
  while (!text.empty()) {
    const std::size_t end = text.find_first_of(",\n");
    std::string_view entry = text.substr(0, end);
    text = end == std::string_view::npos ? std::string_view{} : text.substr(end + 1);
    ++line_number;
    if (const std::size_t hash = entry.find('#'); hash != std::string_view::npos) {
      entry = entry.substr(0, hash);
    }
    entry = trim(entry);
    if (entry.empty()) continue;
    const std::size_t colon = entry.find(':');
    Entry parsed;
    if (colon == std::string_view::npos) {
      parsed = {"key" + std::to_string(keys.entries_.size() + 1), std::string(entry)};
    } else {
      parsed = {std::string(trim(entry.substr(0, colon))),
                std::string(trim(entry.substr(colon + 1)))};
    }
    constexpr std::size_t kMinKeyLength = 16;
    if (parsed.id.empty() || parsed.key.size() < kMinKeyLength) {
      throw std::invalid_argument("API key entry " + std::to_string(line_number) +
                                  ": expected id:key with a key of at least 16 characters");
    }
    for (const Entry& existing : keys.entries_) {
      if (existing.id == parsed.id || existing.key == parsed.key) {
        throw std::invalid_argument("API key entry " + std::to_string(line_number) +
                                    ": repeats the id or key of an earlier entry");
      }
    }
    keys.entries_.push_back(std::move(parsed));
  }
  return keys;
}

std::optional<std::string> ApiKeys::owner_for(std::string_view key) const {
  std::optional<std::string> owner;
  for (const Entry& entry : entries_) {
    if (equal_constant_time(entry.key, key)) owner = entry.id;  // no early exit
  }
  return owner;
}

}  // namespace pedonav::api
