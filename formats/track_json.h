#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/pipeline.h"

namespace pedonav::formats {

// The body of GET /v1/sessions/{id}/track, written straight into one string: a page of 10,000
// points is ~3 MB of text, and as a nlohmann document it took ~10 MB more per request while it
// was built (60 concurrent requests held 537 MB). Numbers are the shortest text that reads back
// to the same double (as nlohmann writes them); a NaN, which SQLite stores as NULL, is null.
std::string track_page_json(const std::string& session_id, std::int64_t next_since_t_ns, bool more,
                            const std::vector<core::TrackPoint>& points);

// The body of GET /v1/sessions/{id}/trajectory as JSON, written the same way: an hour's walk is
// ~7,000 steps, ~850 KB. Points are the steps' positions in the local frame.
std::string trajectory_page_json(const std::string& session_id, std::uint64_t since,
                                 std::uint64_t next_since, bool more,
                                 const std::vector<core::Step>& steps);

}  // namespace pedonav::formats
