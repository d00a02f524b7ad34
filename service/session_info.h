#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/calibration.h"
#include "core/calibration_estimation.h"
#include "core/pipeline.h"
#include "service/session_settings.h"

// What the SessionService answers, as types: the HTTP boundary (api/) writes them as JSON.
namespace pedonav::service {

// A session's running result: the engine's summary and what ingest knows of the batches. The
// store keeps it as summary_json (service/session_result_json.h), rewritten with every batch.
struct SessionResult {
  core::PipelineSummary engine;
  bool ended = false;
  std::vector<std::int64_t> missing_seqs;  // the first kMaxMissingListed
  std::int64_t missing_count = 0;
  std::vector<std::string> warnings;  // the samples' units in doubt (formats::UnitWatch)
};

struct SessionInfo {
  std::string id;  // the client's id, without the owner's prefix the store adds
  std::string device_id;
  std::string name;
  std::int64_t created_at_ms = 0;
  ResolvedSettings settings;
  // The model the stored results were computed with (sessions stored before the Weinberg model
  // say none: theirs was the constant length).
  core::StepLengthModel results_step_length_model = core::StepLengthModel::kConstant;
  std::int64_t batches = 0;
  std::int64_t samples = 0;
  std::int64_t max_seq = -1;  // highest sequence number accepted, -1 before the first
  SessionResult result;
};

struct SessionPage {
  std::vector<SessionInfo> sessions;
  std::optional<std::string> next_cursor;  // the last id of this page when there are more
};

// A step length from a walk of known distance: distance / steps (the paper's method).
struct StepLengthCalibration {
  std::string session_id;
  std::uint64_t steps = 0;
  double distance_m = 0.0;
  double step_length_m = 0.0;
  std::string device_id;
  bool stored = false;  // written to the device's profile
};

struct DeviceProfile {
  std::string device_id;
  std::optional<double> step_length_m;
  std::optional<core::Calibration> calibration;
  std::int64_t updated_at_ms = 0;
};

// A sensor calibration estimated from a still recording; what it cannot estimate keeps the
// device's stored values.
struct CalibrationEstimate {
  std::string device_id;
  std::vector<core::StillSegment> still_segments;
  bool gyroscope_estimated = false;
  bool accelerometer_estimated = false;  // needs six still positions covering every axis' faces
  core::Calibration calibration;
  bool stored = false;
};

// What the step detector saw over a window of a session (the paper's picture 1), and the
// settings that shaped it.
struct SignalWindow {
  std::string session_id;
  std::int64_t from_t_ns = 0;
  std::int64_t to_t_ns = 0;
  core::PipelineSettings settings;
  std::vector<core::SignalPoint> points;
  std::vector<core::Step> steps;  // those in the window
};

}  // namespace pedonav::service
