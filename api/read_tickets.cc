#include "api/read_tickets.h"

#include <openssl/rand.h>

#include <array>
#include <stdexcept>

#include "api/api_keys.h"
#include "service/service_error.h"

namespace pedonav::api {
namespace {

constexpr std::size_t kTicketBytes = 32;
constexpr std::size_t kIndexDigits = 16;  // the lookup key: a ticket's first 64 bits

std::string random_hex() {
  std::array<unsigned char, kTicketBytes> bytes{};
  if (RAND_bytes(bytes.data(), static_cast<int>(bytes.size())) != 1) {
    throw service::unavailable("no random numbers for a read ticket");  // 503, as for push tokens
  }
  static constexpr char kDigits[] = "0123456789abcdef";
  std::string hex;
  hex.reserve(2 * bytes.size());
  for (const unsigned char byte : bytes) {
    hex += kDigits[byte >> 4];
    hex += kDigits[byte & 15u];
  }
  return hex;
}

}  // namespace

ReadTickets::ReadTickets(ReadTicketSettings settings, Clock clock)
    : settings_(settings), clock_(std::move(clock)) {
  if (settings_.max_tickets == 0) throw std::invalid_argument("max_tickets must be at least 1");
}

std::string ReadTickets::issue(const std::string& owner, const std::string& session_id) {
  std::string ticket = random_hex();
  const std::lock_guard lock(mutex_);
  while (entries_.contains(ticket.substr(0, kIndexDigits))) ticket = random_hex();
  const auto now = clock_();
  prune(now);
  while (entries_.size() >= settings_.max_tickets) {
    entries_.erase(order_.front());
    order_.pop_front();
  }
  std::string index = ticket.substr(0, kIndexDigits);
  entries_.emplace(index, Entry{ticket, owner, session_id, now + settings_.lifetime});
  order_.push_back(std::move(index));
  return ticket;
}

std::optional<std::string> ReadTickets::owner_for(std::string_view ticket,
                                                  std::string_view session_id) {
  if (ticket.size() != 2 * kTicketBytes) return std::nullopt;
  const std::lock_guard lock(mutex_);
  const auto now = clock_();
  prune(now);
  const auto found = entries_.find(std::string(ticket.substr(0, kIndexDigits)));
  if (found == entries_.end()) return std::nullopt;
  const Entry& entry = found->second;
  const bool valid = equal_constant_time(entry.secret, ticket) && entry.expires_at > now &&
                     entry.session_id == session_id;
  if (!valid) return std::nullopt;
  return entry.owner;
}

std::size_t ReadTickets::size() const {
  const std::lock_guard lock(mutex_);
  return entries_.size();
}

void ReadTickets::prune(std::chrono::steady_clock::time_point now) {
  while (!order_.empty()) {
    const auto oldest = entries_.find(order_.front());
    if (oldest != entries_.end() && oldest->second.expires_at > now) return;
    if (oldest != entries_.end()) entries_.erase(oldest);
    order_.pop_front();
  }
}

}  // namespace pedonav::api
