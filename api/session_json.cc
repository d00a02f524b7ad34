#include "api/session_json.h"

#include <cmath>

#include "service/session_result_json.h"

namespace pedonav::api {

nlohmann::json session_to_json(const service::SessionInfo& session) {
  const service::SessionResult& result = session.result;
  return {{"id", session.id},
          {"device_id", session.device_id},
          {"name", session.name},
          {"created_at_ms", session.created_at_ms},
          {"status", result.ended ? "ended" : "active"},
          {"settings", service::resolved_to_json(session.settings)},
          {"batches", session.batches},
          {"samples", session.samples},
          {"max_seq", session.max_seq},
          {"missing_seqs", result.missing_seqs},
          {"missing_count", result.missing_count},
          {"last_sample_t_ns", result.engine.last_t_ns},
          {"summary", service::result_to_json(result)}};
}

nlohmann::json session_page_to_json(const service::SessionPage& page) {
  nlohmann::json sessions = nlohmann::json::array();
  for (const service::SessionInfo& session : page.sessions) {
    nlohmann::json item = session_to_json(session);
    item.erase("settings");  // a list shows what each session is, GET /v1/sessions/{id} the rest
    sessions.push_back(std::move(item));
  }
  return {{"sessions", sessions},
          {"next_cursor", page.next_cursor ? nlohmann::json(*page.next_cursor) : nullptr}};
}

nlohmann::json summary_table_to_json(const service::SessionInfo& session) {
  const nlohmann::json summary = service::result_to_json(session.result);
  const core::PipelineSummary& engine = session.result.engine;
  const Eigen::Vector3d& velocity = engine.ins.velocity_mps;
  // Measured, whatever the model: the constant length itself when the model is constant.
  const nlohmann::json mean_step_length_m =
      engine.steps > 0 ? nlohmann::json(engine.distance_m / static_cast<double>(engine.steps))
                       : nlohmann::json();
  return {{"session_id", session.id},
          {"mode", core::mode_name(session.settings.requested.mode)},
          {"step_length_model", core::step_length_model_name(session.results_step_length_model)},
          {"mean_step_length_m", mean_step_length_m},
          {"duration_s", engine.duration_s},
          {"step_mode",
           {{"steps", engine.steps},
            {"distance_m", engine.distance_m},
            {"position_m", summary["position_m"]}}},
          {"ins",
           {{"position_m", summary["ins"]["position_m"]},
            {"velocity_mps", summary["ins"]["velocity_mps"]},
            {"speed_mps", std::hypot(velocity.x(), velocity.y(), velocity.z())},
            {"distance_from_start_m", summary["ins"]["distance_from_start_m"]}}},
          {"heading", summary["heading"]},
          {"streams", summary["streams"]},
          {"status", summary["status"]}};
}

nlohmann::json step_length_to_json(const service::StepLengthCalibration& calibration) {
  return {{"session_id", calibration.session_id}, {"steps", calibration.steps},
          {"distance_m", calibration.distance_m}, {"step_length_m", calibration.step_length_m},
          {"device_id", calibration.device_id},   {"stored", calibration.stored}};
}

nlohmann::json signal_to_json(const service::SignalWindow& window) {
  const core::PipelineSettings& settings = window.settings;
  nlohmann::json points = nlohmann::json::array();
  for (const core::SignalPoint& point : window.points) {
    points.push_back(
        {point.t_ns, point.raw_mps2, point.smoothed_mps2, point.arm_mps2, point.release_mps2});
  }
  nlohmann::json steps = nlohmann::json::array();
  for (const core::Step& step : window.steps) {
    steps.push_back({{"index", step.index}, {"t_ns", step.t_ns}});
  }
  nlohmann::json detection;
  if (settings.step_detection == core::StepDetection::kAdaptive) {
    const core::AdaptiveStepDetectorSettings& a = settings.adaptive_steps;
    detection = {{"kind", "adaptive"},
                 {"window_s", a.window_s},
                 {"k_sigma", a.k_sigma},
                 {"release_sigma", a.release_sigma},
                 {"min_sigma_mps2", a.min_sigma_mps2},
                 {"weak_sigma_mps2", a.weak_sigma_mps2},
                 {"confirm_steps", a.confirm_steps},
                 {"weak_confirm_steps", a.weak_confirm_steps},
                 {"regularity", a.regularity},
                 {"min_interval_s", a.min_interval_s},
                 {"min_interval_fraction", a.min_interval_fraction},
                 {"max_interval_s", a.max_interval_s}};
  } else {
    detection = {{"kind", "threshold"},
                 {"threshold_mps2", settings.steps.threshold_mps2},
                 {"min_interval_s", settings.steps.min_interval_s}};
  }
  return {{"session_id", window.session_id},
          {"from_t_ns", window.from_t_ns},
          {"to_t_ns", window.to_t_ns},
          {"detection", detection},
          {"smoothing",
           {{"window_samples", settings.accel_smoothing.window_samples},
            {"window_s", settings.accel_smoothing.window_s}}},
          {"columns", {"t_ns", "raw_mps2", "smoothed_mps2", "arm_mps2", "release_mps2"}},
          {"points", points},
          {"steps", steps}};
}

}  // namespace pedonav::api
