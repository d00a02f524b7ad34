#pragma once

#include <chrono>
#include <cstddef>
#include <deque>
#include <functional>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <unordered_map>

namespace pedonav::api {

struct ReadTicketSettings {
  // Long enough to open the stream after asking (and for the browser's own reconnects within a
  // minute), short enough that a URL that reached a history or a proxy log is soon worthless.
  std::chrono::seconds lifetime{60};
  std::size_t max_tickets = 10'000;  // held at once, over all owners; the oldest goes first
  // Held at once by one owner (a dashboard needs one per open session view and minute): beyond
  // it the owner's own oldest goes, so one key holder cannot push out everyone else's tickets.
  std::size_t max_tickets_per_owner = 100;
};

// Short-lived read tickets for a session's event stream: a browser's EventSource sends no
// headers, so `GET .../events?ticket=` carries one of these instead of the API key. A ticket is
// 64 random hex digits (256 bits from OpenSSL's generator), bound to one owner and one session
// id, and admits that session's stream until it expires; it may be used more than once in that
// time. Tickets live in memory only (a restart forgets them: the page asks for a new one) and at
// most `max_tickets` are held, `max_tickets_per_owner` of one owner: issuing beyond either drops
// the oldest (of all, or of that owner). Thread-safe. Time is the
// injected monotonic clock, so a change of the wall clock neither extends nor ends a ticket.
class ReadTickets {
 public:
  using Clock = std::function<std::chrono::steady_clock::time_point()>;

  explicit ReadTickets(
      ReadTicketSettings settings = {},
      Clock clock = [] { return std::chrono::steady_clock::now(); });

  // A new ticket for `owner`'s session `session_id`. Throws service::ServiceError (unavailable)
  // without random numbers.
  std::string issue(const std::string& owner, const std::string& session_id);
  // The owner the ticket was issued to, if it is known, unexpired and bound to `session_id`.
  std::optional<std::string> owner_for(std::string_view ticket, std::string_view session_id);

  std::chrono::seconds lifetime() const { return settings_.lifetime; }
  std::size_t size() const;        // tickets held, expired ones not yet pruned included
  std::size_t order_size() const;  // keys in the issue order, stale ones included (for tests)

 private:
  struct Entry {
    std::string secret;  // the whole ticket, compared in constant time
    std::string owner;
    std::string session_id;
    std::chrono::steady_clock::time_point expires_at;
  };
  void prune(std::chrono::steady_clock::time_point now);  // under mutex_
  // Erases the entry at `index` (the oldest of its owner's), if still held; under mutex_.
  void erase_oldest_of_owner(const std::string& index);

  ReadTicketSettings settings_;
  Clock clock_;
  mutable std::mutex mutex_;
  // By the ticket's first 16 hex digits; `order_` holds the same keys oldest first (every ticket
  // has the same lifetime, so also soonest to expire first).
  // An entry dropped for its owner's cap leaves its key in `order_` until it reaches the front.
  std::unordered_map<std::string, Entry> entries_;
  std::deque<std::string> order_;
  std::unordered_map<std::string, std::deque<std::string>> by_owner_;  // keys, oldest first
};

}  // namespace pedonav::api
