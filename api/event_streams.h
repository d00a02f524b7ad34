#pragma once

#include <cstddef>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <variant>

#include "api/http_types.h"

namespace pedonav::api {

struct EventStreamSettings {
  // Open at once over all clients. The server keeps it below its worker pool (at most half of
  // --threads): every open stream holds a worker, and the rest must stay free for batches and
  // health checks.
  std::size_t max_streams = 256;
  // Open at once by the holders of one API key (tickets included: they are issued to a key).
  // Without keys there is no key to count by, and only the two other bounds apply.
  std::size_t max_streams_per_key = 64;
  // Open at once through one read ticket: a dashboard view needs one, and one more while its
  // browser reconnects before the server has seen the old stream close.
  std::size_t max_streams_per_ticket = 4;
  int retry_after_s = 5;  // what a refusal's Retry-After says
};

// Counts the open event streams (GET /v1/sessions/{id}/events), in all, per API key and per read
// ticket, and admits a new one only within every bound: beyond the key's or the ticket's it is
// 429, beyond the total 503, both with Retry-After, and nothing is held. A stream is counted from
// its admission until the last copy of its slot is destroyed (the response's stream function
// keeps it), also when the stream never starts. Thread-safe.
class EventStreams {
 public:
  explicit EventStreams(EventStreamSettings settings = {});

  // Held for as long as a stream is open.
  using Slot = std::shared_ptr<const void>;
  // A slot for a stream of `owner` ("" without keys) through `ticket` (nullopt when the key's
  // header opened it), or the refusal to send instead.
  std::variant<Slot, Response> open(const std::string& owner,
                                    const std::optional<std::string>& ticket,
                                    const std::string& instance);
  std::size_t open_streams() const;
  std::size_t refused_streams() const;  // since the start

 private:
  struct Counts;
  EventStreamSettings settings_;
  std::shared_ptr<Counts> counts_;  // shared with the slots, which may outlive this
};

}  // namespace pedonav::api
