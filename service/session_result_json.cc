#include "service/session_result_json.h"

#include "formats/summary_json.h"

namespace pedonav::service {

nlohmann::json result_to_json(const SessionResult& result) {
  nlohmann::json json = formats::summary_to_json(result.engine);
  json["status"] = result.ended ? "ended" : "active";
  json["missing_seqs"] = result.missing_seqs;
  json["missing_count"] = result.missing_count;
  json["warnings"] = result.warnings;
  return json;
}

SessionResult result_from_json(const nlohmann::json& json) {
  SessionResult result;
  result.engine = formats::summary_from_json(json);
  result.ended = json.value("status", "") == "ended";
  result.missing_seqs = json.value("missing_seqs", std::vector<std::int64_t>{});
  result.missing_count = json.value("missing_count", std::int64_t{0});
  result.warnings = json.value("warnings", std::vector<std::string>{});
  return result;
}

}  // namespace pedonav::service
