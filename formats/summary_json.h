#pragma once

#include <nlohmann/json.hpp>
#include <vector>

#include "core/pipeline.h"
#include "core/simulator.h"

namespace pedonav::formats {

// Wire form of a session's result, shared by `pedonav process --json` and the HTTP API. Numbers
// carry their unit in the name; headings are in radians and also degrees for people.
nlohmann::json summary_to_json(const core::PipelineSummary& summary);
// Reads what summary_to_json wrote (a stored summary; trusted): summary_to_json of the result
// gives the same document. Fields a summary of an older build lacks keep their defaults.
core::PipelineSummary summary_from_json(const nlohmann::json& json);
nlohmann::json step_to_json(const core::Step& step);
nlohmann::json truth_to_json(const core::WalkScenario& scenario, const core::WalkTruth& truth);

}  // namespace pedonav::formats
