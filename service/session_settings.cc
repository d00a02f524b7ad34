#include "service/session_settings.h"

#include <cmath>

#include "formats/calibration_json.h"
#include "formats/field_error.h"

namespace pedonav::service {
namespace {

double finite_number(const nlohmann::json& value, const std::string& pointer, double min,
                     double max) {
  if (!value.is_number() || !std::isfinite(value.get<double>()) || value.get<double>() < min ||
      value.get<double>() > max) {
    throw formats::FieldError(pointer, "expected a number from " + nlohmann::json(min).dump() +
                                           " to " + nlohmann::json(max).dump());
  }
  return value.get<double>();
}

Anchor anchor_from_json(const nlohmann::json& json, const std::string& pointer) {
  if (!json.is_object())
    throw formats::FieldError(pointer, "expected {lat_deg, lon_deg, heading_deg}");
  Anchor anchor;
  bool has_lat = false;
  bool has_lon = false;
  for (const auto& [key, value] : json.items()) {
    if (key == "lat_deg") {
      anchor.lat_deg = finite_number(value, pointer + "/lat_deg", -90.0, 90.0);
      has_lat = true;
    } else if (key == "lon_deg") {
      anchor.lon_deg = finite_number(value, pointer + "/lon_deg", -180.0, 180.0);
      has_lon = true;
    } else if (key == "heading_deg") {
      anchor.heading_deg = finite_number(value, pointer + "/heading_deg", -360.0, 360.0);
    } else {
      throw formats::FieldError(pointer + "/" + key,
                                "unknown field; expected lat_deg, lon_deg, heading_deg");
    }
  }
  if (!has_lat) throw formats::FieldError(pointer + "/lat_deg", "required");
  if (!has_lon) throw formats::FieldError(pointer + "/lon_deg", "required");
  return anchor;
}

}  // namespace

SessionSettings settings_from_json(const nlohmann::json& json, const std::string& pointer) {
  if (!json.is_object()) throw formats::FieldError(pointer, "expected an object");
  SessionSettings settings;
  for (const auto& [key, value] : json.items()) {
    const std::string at = pointer + "/" + key;
    if (key == "mode") {
      const std::optional<core::Mode> mode =
          value.is_string() ? core::parse_mode(value.get<std::string>()) : std::nullopt;
      if (!mode) throw formats::FieldError(at, "expected \"default\" or \"paper\"");
      settings.mode = *mode;
    } else if (key == "step_length_m") {
      settings.step_length_m = finite_number(value, at, 0.1, 3.0);
    } else if (key == "calibration") {
      if (value.is_object() && value.contains("preset")) {
        const nlohmann::json& name = value["preset"];
        const std::optional<core::Calibration> preset =
            name.is_string() ? formats::calibration_preset(name.get<std::string>()) : std::nullopt;
        if (!preset || value.size() != 1) {
          throw formats::FieldError(at + "/preset", "expected \"saleh2012\" or \"identity\" alone");
        }
        settings.calibration = preset;
        settings.calibration_preset = name.get<std::string>();
      } else {
        try {
          settings.calibration = formats::calibration_from_json(value);
        } catch (const formats::FieldError& error) {
          throw formats::FieldError(at + error.pointer(), error.reason());
        }
      }
    } else if (key == "anchor") {
      settings.anchor = anchor_from_json(value, at);
    } else if (key == "gyroscope") {
      if (!value.is_boolean()) throw formats::FieldError(at, "expected true or false");
      settings.gyroscope = value.get<bool>();
    } else {
      throw formats::FieldError(
          at, "unknown field; expected mode, step_length_m, calibration, anchor, gyroscope");
    }
  }
  return settings;
}

nlohmann::json settings_to_json(const SessionSettings& settings) {
  nlohmann::json json = {{"mode", core::mode_name(settings.mode)},
                         {"gyroscope", settings.gyroscope}};
  if (settings.step_length_m) json["step_length_m"] = *settings.step_length_m;
  if (!settings.calibration_preset.empty()) {
    json["calibration"] = {{"preset", settings.calibration_preset}};
  } else if (settings.calibration) {
    json["calibration"] = formats::calibration_to_json(*settings.calibration);
  }
  if (settings.anchor) {
    json["anchor"] = {{"lat_deg", settings.anchor->lat_deg},
                      {"lon_deg", settings.anchor->lon_deg},
                      {"heading_deg", settings.anchor->heading_deg}};
  }
  return json;
}

core::PipelineSettings ResolvedSettings::pipeline() const {
  core::PipelineSettings settings = core::settings_for(requested.mode);
  settings.calibration = calibration;
  // A length the user or the device profile gives replaces the default mode's Weinberg model.
  if (step_length_source != "default") core::set_constant_step_length(settings, step_length_m);
  settings.merge.expected_sensors = 1u << static_cast<unsigned>(core::Sensor::kAccelerometer);
  if (requested.gyroscope) {
    settings.merge.expected_sensors |= 1u << static_cast<unsigned>(core::Sensor::kGyroscope);
  }
  return settings;
}

bool refreshes_device_profile(const nlohmann::json& body) {
  bool refresh = false;
  for (const auto& [key, value] : body.items()) {
    if (key == "device_profile") {
      if (value != "keep" && value != "refresh") {
        throw formats::FieldError("/device_profile",
                                  "expected \"keep\" (the profile the session was resolved with) "
                                  "or \"refresh\" (the device's profile now)");
      }
      refresh = value == "refresh";
    } else if (key != "settings") {
      throw formats::FieldError("/" + key, "unknown field; expected settings, device_profile");
    }
  }
  return refresh;
}

ResolvedSettings resolve_settings(const SessionSettings& requested,
                                  std::optional<double> device_step_length_m,
                                  std::optional<core::Calibration> device_calibration) {
  ResolvedSettings resolved;
  resolved.requested = requested;
  resolved.device_step_length_m = device_step_length_m;
  resolved.device_calibration = device_calibration;
  if (requested.step_length_m) {
    resolved.step_length_m = *requested.step_length_m;
    resolved.step_length_source = "settings";
  } else if (device_step_length_m) {
    resolved.step_length_m = *device_step_length_m;
    resolved.step_length_source = "device";
  } else {
    resolved.step_length_m = core::settings_for(requested.mode).step_length_m;
    resolved.step_length_source = "default";
  }
  if (requested.calibration) {
    resolved.calibration = *requested.calibration;
    resolved.calibration_source = "settings";
  } else if (device_calibration) {
    resolved.calibration = *device_calibration;
    resolved.calibration_source = "device";
  } else {
    resolved.calibration_source = "none";
  }
  return resolved;
}

nlohmann::json resolved_to_json(const ResolvedSettings& resolved) {
  const core::PipelineSettings pipeline = resolved.pipeline();
  nlohmann::json json = {
      {"requested", settings_to_json(resolved.requested)},
      {"mode", core::mode_name(resolved.requested.mode)},
      {"step_length_m", resolved.step_length_m},
      {"step_length_source", resolved.step_length_source},
      {"step_length_model", core::step_length_model_name(pipeline.step_length_model)},
      {"calibration", formats::calibration_to_json(resolved.calibration)},
      {"calibration_source", resolved.calibration_source},
      {"anchor", settings_to_json(resolved.requested).value("anchor", nlohmann::json())}};
  if (pipeline.step_length_model == core::StepLengthModel::kWeinberg) {
    json["weinberg_k"] = pipeline.weinberg_k;
  }
  json["device_profile"] = {
      {"step_length_m", resolved.device_step_length_m
                            ? nlohmann::json(*resolved.device_step_length_m)
                            : nlohmann::json()},
      {"calibration", resolved.device_calibration
                          ? formats::calibration_to_json(*resolved.device_calibration)
                          : nlohmann::json()}};
  return json;
}

ResolvedSettings resolved_from_json(const nlohmann::json& json) {
  ResolvedSettings resolved;
  resolved.requested = settings_from_json(json.at("requested"), "/requested");
  resolved.step_length_m = json.at("step_length_m").get<double>();
  resolved.step_length_source = json.at("step_length_source").get<std::string>();
  resolved.calibration = formats::calibration_from_json(json.at("calibration"));
  resolved.calibration_source = json.at("calibration_source").get<std::string>();
  if (json.contains("device_profile")) {
    const nlohmann::json& profile = json["device_profile"];
    if (!profile.at("step_length_m").is_null()) {
      resolved.device_step_length_m = profile["step_length_m"].get<double>();
    }
    if (!profile.at("calibration").is_null()) {
      resolved.device_calibration = formats::calibration_from_json(profile["calibration"]);
    }
  } else {
    if (resolved.step_length_source == "device") {
      resolved.device_step_length_m = resolved.step_length_m;
    }
    if (resolved.calibration_source == "device") resolved.device_calibration = resolved.calibration;
  }
  return resolved;
}

}  // namespace pedonav::service
