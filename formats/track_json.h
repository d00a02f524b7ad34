#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "core/pipeline.h"

namespace pedonav::formats {

// The body of GET /v1/sessions/{id}/track, written straight into one string: a page of 10,000
// points is ~3 MB of text, and as a nlohmann document it took ~10 MB more per request while it
// was built (60 concurrent requests held 537 MB). Numbers are the shortest text that reads back
// to the same double (as nlohmann writes them); a NaN, which SQLite stores as NULL, is null.
std::string track_page_json(const std::string& session_id, std::int64_t next_since_t_ns, bool more,
                            const std::vector<core::TrackPoint>& points);

// A trajectory's points as JSON text, each step written once: formatting the numbers (to_chars)
// was ~85 % of the server's time in a GET of a 1-hour session's 7,000 points (1.7 ms each time),
// and a page is now a copy of a range of this text.
class TrajectoryPointsText {
 public:
  // Writes the steps past those already held; `steps` are a pipeline's, in index order, and the
  // text is cleared whenever the pipeline forgets some (positions here are positions there).
  void extend(const std::vector<core::Step>& steps);
  void clear();
  std::size_t size() const { return starts_.size(); }
  // Points [first, first + count) as comma-separated JSON objects.
  std::string_view range(std::size_t first, std::size_t count) const;

 private:
  std::string text_;                 // every point followed by a comma
  std::vector<std::size_t> starts_;  // where each point begins in text_
};

// The body of GET /v1/sessions/{id}/trajectory as JSON, written the same way: an hour's walk is
// ~7,000 steps, ~850 KB. Points are the steps' positions in the local frame; `points` is a range
// of a TrajectoryPointsText.
std::string trajectory_page_json(const std::string& session_id, std::uint64_t since,
                                 std::uint64_t next_since, bool more, std::string_view points);
std::string trajectory_page_json(const std::string& session_id, std::uint64_t since,
                                 std::uint64_t next_since, bool more,
                                 const std::vector<core::Step>& steps);

}  // namespace pedonav::formats
