#pragma once

#include <nlohmann/json.hpp>

#include "service/session_info.h"

// The wire form of device profiles and calibration estimates (api/openapi.json: Device, and the
// estimate of POST /v1/devices/{id}/calibration/estimate).
namespace pedonav::api {

nlohmann::json device_to_json(const service::DeviceProfile& profile);
nlohmann::json estimate_to_json(const service::CalibrationEstimate& estimate);

}  // namespace pedonav::api
