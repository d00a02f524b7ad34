#pragma once

#include <nlohmann/json.hpp>
#include <optional>
#include <string_view>

#include "core/calibration.h"

namespace pedonav::formats {

// {"accelerometer": {"scale": [kx, ky, kz], "bias": [bx, by, bz]}, "gyroscope": {...}}, biases in
// m/s² and rad/s. Either sensor may be omitted (identity). Throws FieldError with the pointer of
// the first bad value.
core::Calibration calibration_from_json(const nlohmann::json& json);
nlohmann::json calibration_to_json(const core::Calibration& calibration);

// Named calibrations: "identity" and "saleh2012" (the paper's phone).
std::optional<core::Calibration> calibration_preset(std::string_view name);

}  // namespace pedonav::formats
