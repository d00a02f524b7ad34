#include "api/event_streams.h"

#include "api/problem.h"

namespace pedonav::api {
namespace {

std::size_t count_in(const std::map<std::string, std::size_t>& counts, const std::string& name) {
  const auto found = counts.find(name);
  return found == counts.end() ? 0 : found->second;
}

}  // namespace

struct EventStreams::Counts {
  std::mutex mutex;  // everything below
  std::size_t total = 0;
  std::size_t refused = 0;
  std::map<std::string, std::size_t> per_key;     // by owner; entries at zero are erased
  std::map<std::string, std::size_t> per_ticket;  // by the whole ticket

  // Undoes one admission.
  void release(const std::string& owner, const std::optional<std::string>& ticket) {
    const std::lock_guard lock(mutex);
    --total;
    const auto drop = [](std::map<std::string, std::size_t>& counts, const std::string& name) {
      const auto found = counts.find(name);
      if (found != counts.end() && --found->second == 0) counts.erase(found);
    };
    if (!owner.empty()) drop(per_key, owner);
    if (ticket) drop(per_ticket, *ticket);
  }
};

EventStreams::EventStreams(EventStreamSettings settings)
    : settings_(settings), counts_(std::make_shared<Counts>()) {}

std::variant<EventStreams::Slot, Response> EventStreams::open(
    const std::string& owner, const std::optional<std::string>& ticket,
    const std::string& instance) {
  const auto refuse = [&](int status, const std::string& detail) {
    ++counts_->refused;  // under the lock: only called within it
    Response response = problem_response(
        status, status == 429 ? "Too Many Requests" : "Service Unavailable", detail, "", instance);
    response.headers.emplace_back("Retry-After", std::to_string(settings_.retry_after_s));
    return response;
  };
  {
    const std::lock_guard lock(counts_->mutex);
    if (ticket && count_in(counts_->per_ticket, *ticket) >= settings_.max_streams_per_ticket) {
      return refuse(429, std::to_string(settings_.max_streams_per_ticket) +
                             " event streams are open with this ticket; close one first");
    }
    if (!owner.empty() && count_in(counts_->per_key, owner) >= settings_.max_streams_per_key) {
      return refuse(429, std::to_string(settings_.max_streams_per_key) +
                             " event streams are open for this API key; close one first");
    }
    if (counts_->total >= settings_.max_streams) {
      return refuse(503, std::to_string(settings_.max_streams) +
                             " event streams are open on this server; retry later");
    }
    ++counts_->total;
    if (!owner.empty()) ++counts_->per_key[owner];
    if (ticket) ++counts_->per_ticket[*ticket];
  }
  const std::shared_ptr<Counts> counts = counts_;
  return Slot(static_cast<const void*>(counts.get()),
              [counts, owner, ticket](const void*) { counts->release(owner, ticket); });
}

std::size_t EventStreams::open_streams() const {
  const std::lock_guard lock(counts_->mutex);
  return counts_->total;
}

std::size_t EventStreams::refused_streams() const {
  const std::lock_guard lock(counts_->mutex);
  return counts_->refused;
}

}  // namespace pedonav::api
