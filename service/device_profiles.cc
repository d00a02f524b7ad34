// SessionService: device profiles, their sensor calibration (set, or estimated from still
// recordings) and step length (calibrated from a session walked over a known distance).
#include <mutex>

#include "core/calibration_estimation.h"
#include "formats/batch_codec.h"
#include "formats/calibration_json.h"
#include "formats/field_error.h"
#include "service/service_error.h"
#include "service/session_internals.h"
#include "service/session_service.h"

namespace pedonav::service {

std::optional<storage::DeviceRecord> SessionService::device(const std::string& owner,
                                                            const std::string& device_id) {
  if (device_id.empty()) return std::nullopt;
  return store_.find_device(owner, device_id);
}

StepLengthCalibration SessionService::calibrate_step_length(const std::string& owner,
                                                            const std::string& id,
                                                            const nlohmann::json& body) {
  if (!body.is_object())
    throw formats::FieldError("", "expected {\"distance_m\": ..., \"store\": true}");
  for (const auto& [key, value] : body.items()) {
    if (key != "distance_m" && key != "store") {
      throw formats::FieldError("/" + key, "unknown field; expected distance_m, store");
    }
  }
  if (!body.contains("distance_m") || !body["distance_m"].is_number() ||
      !(body["distance_m"].get<double>() > 0.0) ||
      !std::isfinite(body["distance_m"].get<double>())) {
    throw formats::FieldError("/distance_m",
                              "expected the true distance walked, a positive number of metres");
  }
  if (body.contains("store") && !body["store"].is_boolean()) {
    throw formats::FieldError("/store", "expected true or false");
  }
  const double distance_m = body["distance_m"].get<double>();
  const bool store = body.value("store", false);
  const std::optional<storage::SessionRecord> record =
      store_.find_session(owner, storage_key(owner, id));
  if (!record) throw not_found("no session " + id);
  const std::uint64_t steps = session_info(*record).result.engine.steps;
  if (steps == 0) throw unprocessable("the session has no steps to divide the distance by", "");
  // The paper's method: the distance of a walk of known length divided by the steps counted.
  const double step_length_m = distance_m / static_cast<double>(steps);
  bool stored = false;
  if (store && !record->device_id.empty()) {
    store_.put_device_step_length(owner, record->device_id, step_length_m, now_ms_());
    stored = true;
  }
  return {id, steps, distance_m, step_length_m, record->device_id, stored};
}

namespace {

DeviceProfile device_profile(const storage::DeviceRecord& record) {
  DeviceProfile profile{record.device_id, record.step_length_m, std::nullopt, record.updated_at_ms};
  if (!record.calibration_json.empty()) {
    profile.calibration =
        formats::calibration_from_json(nlohmann::json::parse(record.calibration_json));
  }
  return profile;
}

}  // namespace

DeviceProfile SessionService::get_device(const std::string& owner, const std::string& device_id) {
  const std::optional<storage::DeviceRecord> profile = store_.find_device(owner, device_id);
  if (!profile) throw not_found("no profile for device " + device_id);
  return device_profile(*profile);
}

DeviceProfile SessionService::put_device_calibration(const std::string& owner,
                                                     const std::string& device_id,
                                                     const nlohmann::json& body) {
  const core::Calibration calibration = formats::calibration_from_json(body);
  const std::lock_guard lock(calibrations_mutex_);
  return store_calibration(owner, device_id, calibration);
}

DeviceProfile SessionService::store_calibration(const std::string& owner,
                                                const std::string& device_id,
                                                const core::Calibration& calibration) {
  store_.put_device_calibration(owner, device_id, formats::calibration_to_json(calibration).dump(),
                                now_ms_());
  // The profile as stored, with a step length that another request may have set meanwhile.
  const std::optional<storage::DeviceRecord> profile = store_.find_device(owner, device_id);
  if (!profile) throw unavailable("device " + device_id + " was not stored; try again");
  return device_profile(*profile);
}

CalibrationEstimate SessionService::estimate_device_calibration(const std::string& owner,
                                                                const std::string& device_id,
                                                                std::string_view body, bool store) {
  const formats::ParsedBatch recording =
      formats::parse_batch(body, limits_.max_samples_per_batch, false);
  std::vector<core::Sample> accel;
  std::vector<core::Sample> gyro;
  for (const core::Sample& sample : recording.samples) {
    if (sample.sensor == core::Sensor::kAccelerometer) accel.push_back(sample);
    if (sample.sensor == core::Sensor::kGyroscope) gyro.push_back(sample);
  }
  if (accel.empty())
    throw formats::FieldError("/accelerometer", "required: the still recording's samples");
  const std::vector<core::StillSegment> segments = core::find_still_segments(accel, {});
  if (segments.empty()) {
    throw unprocessable("no still stretch of at least 1 s: lay the phone down and keep it still",
                        "/accelerometer");
  }
  // What the recording cannot estimate keeps the device's stored calibration: a still recording in
  // one orientation gives the gyroscope bias only, not the accelerometer's K and b.
  CalibrationEstimate estimate;
  estimate.device_id = device_id;
  estimate.still_segments = segments;
  core::Calibration& calibration = estimate.calibration;
  // Read, merged and written under the lock that PUT /calibration takes, so that a calibration
  // stored meanwhile is not overwritten by the values read before it.
  std::unique_lock lock(calibrations_mutex_, std::defer_lock);
  if (store) lock.lock();
  if (const std::optional<storage::DeviceRecord> profile = device(owner, device_id);
      profile && !profile->calibration_json.empty()) {
    calibration = formats::calibration_from_json(nlohmann::json::parse(profile->calibration_json));
  }
  std::vector<Eigen::Vector3d> means;
  Eigen::Vector3d gyro_bias_sum = Eigen::Vector3d::Zero();
  double gyro_weight = 0.0;
  for (const core::StillSegment& segment : segments) {
    means.push_back(segment.mean);
    if (const std::optional<Eigen::Vector3d> bias =
            core::estimate_gyro_bias(gyro, segment.start_t_ns, segment.end_t_ns)) {
      const auto weight = static_cast<double>(segment.sample_count);
      gyro_bias_sum += weight * *bias;
      gyro_weight += weight;
    }
  }
  if (gyro_weight > 0.0) calibration.gyroscope.bias = gyro_bias_sum / gyro_weight;
  estimate.gyroscope_estimated = gyro_weight > 0.0;
  const std::optional<core::AxisCalibration> accel_calibration =
      core::estimate_accel_calibration(means, core::kStandardGravityMps2);
  if (accel_calibration) calibration.accelerometer = *accel_calibration;
  estimate.accelerometer_estimated = accel_calibration.has_value();
  estimate.stored = store;
  if (store) store_calibration(owner, device_id, calibration);
  return estimate;
}

}  // namespace pedonav::service
