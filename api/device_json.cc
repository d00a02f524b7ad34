#include "api/device_json.h"

#include "formats/calibration_json.h"

namespace pedonav::api {

nlohmann::json device_to_json(const service::DeviceProfile& profile) {
  return {
      {"device_id", profile.device_id},
      {"step_length_m", profile.step_length_m ? nlohmann::json(*profile.step_length_m) : nullptr},
      {"calibration",
       profile.calibration ? formats::calibration_to_json(*profile.calibration) : nullptr},
      {"updated_at_ms", profile.updated_at_ms}};
}

nlohmann::json estimate_to_json(const service::CalibrationEstimate& estimate) {
  nlohmann::json segments = nlohmann::json::array();
  for (const core::StillSegment& segment : estimate.still_segments) {
    segments.push_back(
        {{"start_t_ns", segment.start_t_ns},
         {"end_t_ns", segment.end_t_ns},
         {"accel_mean_mps2", {segment.mean.x(), segment.mean.y(), segment.mean.z()}}});
  }
  nlohmann::json json = {{"device_id", estimate.device_id},
                         {"still_segments", segments},
                         {"gyroscope_estimated", estimate.gyroscope_estimated},
                         {"accelerometer_estimated", estimate.accelerometer_estimated},
                         {"calibration", formats::calibration_to_json(estimate.calibration)},
                         {"stored", estimate.stored}};
  if (!estimate.accelerometer_estimated) {
    json["accelerometer_note"] =
        "needs at least six still positions covering both faces of every axis";
  }
  return json;
}

}  // namespace pedonav::api
