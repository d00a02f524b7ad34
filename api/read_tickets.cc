#include "api/read_tickets.h"

#include <algorithm>
#include <stdexcept>

#include "api/api_keys.h"
#include "service/secrets.h"

namespace pedonav::api {
namespace {

constexpr std::size_t kTicketBytes = 32;
constexpr std::size_t kIndexDigits = 16;  // the lookup key: a ticket's first 64 bits

}  // namespace

ReadTickets::ReadTickets(ReadTicketSettings settings, Clock clock)
    : settings_(settings), clock_(std::move(clock)) {
  if (settings_.max_tickets == 0 || settings_.max_tickets_per_owner == 0) {
    throw std::invalid_argument("max_tickets and max_tickets_per_owner must be at least 1");
  }
}

std::string ReadTickets::issue(const std::string& owner, const std::string& session_id) {
  std::string ticket = service::random_hex(kTicketBytes);
  const std::lock_guard lock(mutex_);
  while (entries_.contains(ticket.substr(0, kIndexDigits)))
    ticket = service::random_hex(kTicketBytes);
  const auto now = clock_();
  prune(now);
  // Each issue keeps an owner within its cap, so at most one of its tickets goes here.
  if (const auto own = by_owner_.find(owner);
      own != by_owner_.end() && own->second.size() >= settings_.max_tickets_per_owner) {
    erase_oldest_of_owner(std::string(own->second.front()));
  }
  // Tickets dropped for their owner's cap leave their keys in order_ behind older live ones:
  // compacted when they outnumber the held tickets, so order_ stays within twice max_tickets.
  if (order_.size() > 2 * entries_.size() + 16) {
    std::erase_if(order_, [this](const std::string& key) { return !entries_.contains(key); });
  }
  while (entries_.size() >= settings_.max_tickets) {
    erase_oldest_of_owner(order_.front());
    order_.pop_front();
  }
  std::string index = ticket.substr(0, kIndexDigits);
  entries_.emplace(index, Entry{ticket, owner, session_id, now + settings_.lifetime});
  by_owner_[owner].push_back(index);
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

std::size_t ReadTickets::order_size() const {
  const std::lock_guard lock(mutex_);
  return order_.size();
}

void ReadTickets::prune(std::chrono::steady_clock::time_point now) {
  while (!order_.empty()) {
    const auto oldest = entries_.find(order_.front());
    if (oldest != entries_.end() && oldest->second.expires_at > now) return;
    erase_oldest_of_owner(order_.front());
    order_.pop_front();
  }
}

void ReadTickets::erase_oldest_of_owner(const std::string& index) {
  const auto entry = entries_.find(index);
  if (entry == entries_.end()) return;  // already dropped for its owner's cap
  // Every ticket lives as long, so the oldest held of all is also the oldest of its owner's.
  const auto own = by_owner_.find(entry->second.owner);
  if (own != by_owner_.end()) {
    std::deque<std::string>& keys = own->second;
    if (!keys.empty() && keys.front() == index) {
      keys.pop_front();
    } else {
      std::erase(keys, index);
    }
    if (keys.empty()) by_owner_.erase(own);
  }
  entries_.erase(entry);
}

}  // namespace pedonav::api
