#pragma once

#include <cstdint>
#include <iterator>
#include <map>
#include <vector>

namespace pedonav::service {

// The sequence numbers a session has received, as disjoint runs [first, last]: a session fed in
// order is one run, so acknowledging a batch costs O(1) however long the session is, and listing
// what is missing costs O(gaps), not O(batches).
class SeqRanges {
 public:
  bool empty() const { return runs_.empty(); }
  std::int64_t max() const { return std::prev(runs_.end())->second; }  // not empty()
  bool contains(std::int64_t seq) const {
    auto after = runs_.upper_bound(seq);
    return after != runs_.begin() && std::prev(after)->second >= seq;
  }
  // Adds seq (a no-op when present), merging it with the runs it touches.
  void insert(std::int64_t seq);
  void clear() { runs_.clear(); }

  // The sequence numbers below max() never received: the first `max_listed` of them, and how many
  // there are in all.
  std::vector<std::int64_t> missing(std::size_t max_listed, std::int64_t* count) const;

 private:
  std::map<std::int64_t, std::int64_t> runs_;  // first → last, both inclusive
};

}  // namespace pedonav::service
