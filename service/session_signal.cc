// SessionService: the step-detection signal of a window of a session, replayed from its stored
// raw batches.
#include <algorithm>

#include "service/service_error.h"
#include "service/session_internals.h"
#include "service/session_service.h"

namespace pedonav::service {

SignalWindow SessionService::signal(const std::string& owner, const std::string& id,
                                    std::optional<std::int64_t> from_t_ns,
                                    std::optional<std::int64_t> to_t_ns,
                                    std::int64_t default_window_ns) {
  const std::optional<storage::SessionRecord> record =
      store_.find_session(owner, storage_key(owner, id));
  if (!record) throw not_found("no session " + id);
  SignalWindow window;
  window.session_id = id;
  window.settings = resolved_from_json(nlohmann::json::parse(record->settings_json)).pipeline();
  // The stored batches replayed in sequence order through a pipeline of the session's settings
  // reproduce what its detector saw, sample for sample: the same merge (samples it dropped as late
  // are not shown), smoothing and band. A walk's first step is confirmed by the second, up to
  // max_interval_s later, so the replay runs on that long past the window.
  const auto confirm_ns =
      static_cast<std::int64_t>(window.settings.adaptive_steps.max_interval_s * 1e9);
  core::Pipeline replay(window.settings);
  std::int64_t& from = window.from_t_ns;
  std::int64_t& to = window.to_t_ns;
  from = from_t_ns.value_or(0);
  to = to_t_ns.value_or(0);
  bool started = false;
  bool past_window = false;
  replay.set_signal_observer([&](const core::SignalPoint& point) {
    if (!started) {
      started = true;
      if (!from_t_ns) from = point.t_ns;
      if (!to_t_ns) to = from + default_window_ns;
    }
    if (point.t_ns > to + confirm_ns) past_window = true;
    if (point.t_ns >= from && point.t_ns <= to) window.points.push_back(point);
  });
  for (const storage::BatchRecord& batch : store_.load_batches(record->id)) {
    replay.add(stored_samples(batch));
    if (past_window) break;
  }
  if (!past_window && is_ended(record->summary_json))
    replay.finish();  // as the session's own pipeline did
  for (const core::Step& step : replay.steps()) {
    if (step.t_ns > to) break;
    if (step.t_ns >= from) window.steps.push_back(step);
  }
  return window;
}

}  // namespace pedonav::service
