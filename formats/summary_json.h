#pragma once

#include <nlohmann/json.hpp>
#include <vector>

#include "core/pipeline.h"
#include "core/simulator.h"

namespace pedonav::formats {

// Wire form of a session's result, shared by `pedonav process --json` and the HTTP API. Numbers
// carry their unit in the name; headings are in radians and also degrees for people.
nlohmann::json summary_to_json(const core::PipelineSummary& summary);
nlohmann::json step_to_json(const core::Step& step);
nlohmann::json truth_to_json(const core::WalkScenario& scenario, const core::WalkTruth& truth);

}  // namespace pedonav::formats
