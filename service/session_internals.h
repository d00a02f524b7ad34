#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <vector>

// Internal to service/, shared by the SessionService files: the store's key of a session, and the
// sequence numbers a session lacks.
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

inline constexpr std::size_t kMaxMissingListed = 100;

// Sequence numbers below the highest received that never arrived: counted gap by gap between the
// stored ones (a gap of 2^52 costs no more than a gap of one), the first hundred listed.
inline std::vector<std::int64_t> missing_seqs(const std::set<std::int64_t>& seqs,
                                              std::int64_t* count) {
  std::vector<std::int64_t> missing;
  *count = 0;
  std::int64_t expected = 0;
  for (const std::int64_t seq : seqs) {
    *count += seq - expected;
    for (std::int64_t gap = expected; gap < seq && missing.size() < kMaxMissingListed; ++gap) {
      missing.push_back(gap);
    }
    expected = seq + 1;
  }
  return missing;
}

}  // namespace pedonav::service
