#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/stream_merger.h"
#include "formats/batch_codec.h"
#include "service/session_info.h"
#include "storage/store.h"

// Internal to service/, shared by the SessionService files: the store's key of a session.
namespace pedonav::service {

// Session ids are the client's and scoped to their owner: the store, whose ids are unique across
// owners, keeps owner "alice"'s session "s1" as "alice~s1" ('~' is never in a session id), so two
// API keys can use the same id and neither can learn which ids the other holds.
inline std::string storage_key(const std::string& owner, const std::string& id) {
  return owner.empty() ? id : owner + "~" + id;
}

inline std::string public_id(const std::string& key) { return key.substr(key.rfind('~') + 1); }

// Whether a stored session was ended: its summary says so.
inline bool is_ended(const std::string& summary_json) {
  return nlohmann::json::parse(summary_json).value("status", "") == "ended";
}

// A stored batch's samples in time order, as ingest feeds them: batches stored before they were
// kept in time order are ordered again.
inline std::vector<core::Sample> stored_samples(const storage::BatchRecord& batch) {
  return core::time_ordered(formats::unpack_samples(batch.payload));
}

// A stored session as the service answers it.
SessionInfo session_info(const storage::SessionRecord& record);

// How many missing sequence numbers an acknowledgement and a summary list (the count is complete).
inline constexpr std::size_t kMaxMissingListed = 100;

// A session's steps are written to the store once this many are without a row (and when it ends or
// is recomputed, goes idle, or the server stops): each write of them dirties a b-tree page of the
// session's own, and a build that wrote none posted 11-16 % more batches a second under 64
// connections. A session being fed keeps them in memory until then (trim_steps never forgets
// one), and a session loaded with steps behind, after a crash, writes them from its replay.
inline constexpr std::uint64_t kStepsWrittenTogether = 32;

}  // namespace pedonav::service
