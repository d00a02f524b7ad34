#pragma once

#include <cstddef>
#include <string>
#include <string_view>

// Secrets the service hands out: random, written as hex, kept as their digest.
namespace pedonav::service {

// `bytes` (at most 64) cryptographically random bytes as lower-case hex (push tokens, read
// tickets); ServiceError kUnavailable (503) when the system gives no random numbers.
std::string random_hex(std::size_t bytes);

// The SHA-256 of `text` as lower-case hex: what is stored of a secret.
std::string sha256_hex(std::string_view text);

}  // namespace pedonav::service
