#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "service/session_info.h"

namespace pedonav::service {

// A session's result as the store keeps it (summary_json) and the API serves it (`summary`): the
// engine's summary (formats/summary_json.h) with "status" ("active", "ended"), "missing_seqs",
// "missing_count" and "warnings".
nlohmann::json result_to_json(const SessionResult& result);
// result_to_json(result).dump(), byte for byte, written straight into one string: the service
// stores it with every batch, and building the document (~45 map nodes and key strings) was ~10 %
// of the server's CPU under 64 connections posting back to back.
std::string result_json_text(const SessionResult& result);
// Reads what result_to_json wrote; fields an older build did not write keep their defaults.
SessionResult result_from_json(const nlohmann::json& json);

}  // namespace pedonav::service
