#pragma once

#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "core/calibration.h"
#include "core/pipeline.h"

namespace pedonav::service {

// Where the local frame starts on Earth: the first position and the bearing of the phone's initial
// forward direction (the local +Y), clockwise from true north.
struct Anchor {
  double lat_deg = 0.0;
  double lon_deg = 0.0;
  double heading_deg = 0.0;
};

// What a client asks for when it creates or re-processes a session. Unset values fall back to the
// device's profile, then to the defaults.
struct SessionSettings {
  core::Mode mode = core::Mode::kDefault;
  std::optional<double> step_length_m;
  std::optional<core::Calibration> calibration;  // explicit K and b, or from a preset
  std::string calibration_preset;                // the preset's name when one was named
  std::optional<Anchor> anchor;
  bool gyroscope = true;  // false: accelerometer-only phone, the merger does not wait for one
};

// The settings a session actually runs with, stored with it so that a replay after a restart uses
// exactly the same values even when the device profile has changed since.
struct ResolvedSettings {
  SessionSettings requested;
  double step_length_m = 0.75;
  std::string step_length_source;  // "settings", "device" or "default"
  core::Calibration calibration;
  std::string calibration_source;  // "settings", "device" or "none"
  // The device's profile when these were resolved, used or not: a PATCH resolves against these,
  // not the profile of now (another session may have stored one since), unless asked to.
  std::optional<double> device_step_length_m;
  std::optional<core::Calibration> device_calibration;

  core::PipelineSettings pipeline() const;
};

// {"mode", "step_length_m", "calibration": {"preset": "saleh2012"} | {"accelerometer", ...},
//  "anchor": {"lat_deg", "lon_deg", "heading_deg"}, "gyroscope": true}; throws FieldError with
// pointers under `pointer`.
SessionSettings settings_from_json(const nlohmann::json& json, const std::string& pointer);
nlohmann::json settings_to_json(const SessionSettings& settings);

// Of a PATCH body {"settings": {...}, "device_profile": "keep" | "refresh"}: whether it asks to
// resolve against the device's profile of now ("refresh") rather than the one the session was
// resolved with ("keep", the default). Throws FieldError for another field or value.
bool refreshes_device_profile(const nlohmann::json& body);

ResolvedSettings resolve_settings(const SessionSettings& requested,
                                  std::optional<double> device_step_length_m,
                                  std::optional<core::Calibration> device_calibration);
nlohmann::json resolved_to_json(const ResolvedSettings& resolved);
// Reads what resolved_to_json wrote (the stored form; trusted, but still checked). Settings
// stored before the device profile was kept with them recorded it only where it was used.
ResolvedSettings resolved_from_json(const nlohmann::json& json);

}  // namespace pedonav::service
