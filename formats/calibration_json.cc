#include "formats/calibration_json.h"

#include <cmath>
#include <string>

#include "formats/field_error.h"

namespace pedonav::formats {
namespace {

Eigen::Vector3d vector3_from_json(const nlohmann::json& json, const std::string& pointer) {
  if (!json.is_array() || json.size() != 3) {
    throw FieldError(pointer, "expected an array of 3 numbers");
  }
  Eigen::Vector3d v;
  for (std::size_t i = 0; i < 3; ++i) {
    const nlohmann::json& item = json[i];
    if (!item.is_number() || !std::isfinite(item.get<double>())) {
      throw FieldError(pointer + "/" + std::to_string(i), "expected a finite number");
    }
    v(static_cast<Eigen::Index>(i)) = item.get<double>();
  }
  return v;
}

core::AxisCalibration axis_from_json(const nlohmann::json& json, const std::string& pointer) {
  if (!json.is_object()) throw FieldError(pointer, "expected an object with scale and bias");
  core::AxisCalibration axis;
  for (const auto& [key, value] : json.items()) {
    if (key == "scale") {
      axis.scale = vector3_from_json(value, pointer + "/scale");
    } else if (key == "bias") {
      axis.bias = vector3_from_json(value, pointer + "/bias");
    } else {
      throw FieldError(pointer + "/" + key, "unknown field; expected scale or bias");
    }
  }
  if (!core::is_valid(axis)) throw FieldError(pointer + "/scale", "a scale must not be zero");
  return axis;
}

nlohmann::json axis_to_json(const core::AxisCalibration& axis) {
  return {{"scale", {axis.scale.x(), axis.scale.y(), axis.scale.z()}},
          {"bias", {axis.bias.x(), axis.bias.y(), axis.bias.z()}}};
}

}  // namespace

core::Calibration calibration_from_json(const nlohmann::json& json) {
  if (!json.is_object())
    throw FieldError("", "expected an object with accelerometer and gyroscope");
  core::Calibration calibration;
  for (const auto& [key, value] : json.items()) {
    if (key == "accelerometer") {
      calibration.accelerometer = axis_from_json(value, "/accelerometer");
    } else if (key == "gyroscope") {
      calibration.gyroscope = axis_from_json(value, "/gyroscope");
    } else {
      throw FieldError("/" + key, "unknown field; expected accelerometer or gyroscope");
    }
  }
  return calibration;
}

nlohmann::json calibration_to_json(const core::Calibration& calibration) {
  return {{"accelerometer", axis_to_json(calibration.accelerometer)},
          {"gyroscope", axis_to_json(calibration.gyroscope)}};
}

std::optional<core::Calibration> calibration_preset(std::string_view name) {
  if (name == "identity") return core::Calibration{};
  if (name == "saleh2012") return core::saleh2012_calibration();
  return std::nullopt;
}

}  // namespace pedonav::formats
