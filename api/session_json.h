#pragma once

#include <nlohmann/json.hpp>

#include "service/session_info.h"

// The wire form of what SessionService answers about sessions (api/openapi.json names each one).
namespace pedonav::api {

nlohmann::json session_to_json(const service::SessionInfo& session);    // Session
nlohmann::json session_page_to_json(const service::SessionPage& page);  // SessionPage
// The paper's final table: step mode beside the pure inertial solution (Summary).
nlohmann::json summary_table_to_json(const service::SessionInfo& session);
nlohmann::json step_length_to_json(const service::StepLengthCalibration& calibration);
nlohmann::json signal_to_json(const service::SignalWindow& window);  // the step signal

}  // namespace pedonav::api
