#include "service/seq_ranges.h"

namespace pedonav::service {

void SeqRanges::insert(std::int64_t seq) {
  if (contains(seq)) return;
  auto next = runs_.upper_bound(seq);
  const bool joins_previous = next != runs_.begin() && std::prev(next)->second == seq - 1;
  const bool joins_next = next != runs_.end() && next->first == seq + 1;
  if (joins_previous && joins_next) {
    std::prev(next)->second = next->second;
    runs_.erase(next);
  } else if (joins_previous) {
    std::prev(next)->second = seq;
  } else if (joins_next) {
    const std::int64_t last = next->second;
    runs_.erase(next);
    runs_.emplace(seq, last);
  } else {
    runs_.emplace_hint(next, seq, seq);
  }
}

std::vector<std::int64_t> SeqRanges::missing(std::size_t max_listed, std::int64_t* count) const {
  std::vector<std::int64_t> listed;
  *count = 0;
  std::int64_t expected = 0;
  for (const auto& [first, last] : runs_) {
    *count += first - expected;
    for (std::int64_t gap = expected; gap < first && listed.size() < max_listed; ++gap) {
      listed.push_back(gap);
    }
    expected = last + 1;
  }
  return listed;
}

}  // namespace pedonav::service
