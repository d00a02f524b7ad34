#include "api/routes.h"

#include <memory>

#include "api/device_handlers.h"
#include "api/handler_support.h"
#include "api/problem.h"
#include "api/push_handlers.h"
#include "api/session_handlers.h"
#include "api/trajectory_handlers.h"
#include "api/upload_handlers.h"

namespace pedonav::api {
namespace {

const std::string kSessionPath = std::string("/v1/sessions/(") + service::kSessionIdPattern + ")";
const std::string kDevicePath = std::string("/v1/devices/(") + service::kDeviceIdPattern + ")";
const std::string kPushTokenPath = "/v1/push-tokens/(pt_[0-9a-f]{16})";
// The secret is in the URL: Sensor Logger sends no Authorization header.
const std::string kSensorLoggerPushPath = "/v1/push/sensorlogger/([A-Za-z0-9_-]{1,200})";

// One 401 for a missing or wrong key and a wrong, expired or another session's ticket alike.
ApiError unauthorized() {
  return ApiError(401, "Unauthorized", "send Authorization: Bearer <API key>");
}

// Authorization: Bearer <key> → request.owner; ApiError 401 without a known key.
Authenticator bearer_authenticator(const ApiKeys& keys) {
  return [&keys](Request& request) {
    const std::string authorization = request.header("authorization").value_or("");
    constexpr std::string_view kBearer = "Bearer ";
    const std::optional<std::string> owner =
        authorization.starts_with(kBearer) ? keys.owner_for(authorization.substr(kBearer.size()))
                                           : std::nullopt;
    if (!owner) throw unauthorized();
    request.owner = *owner;
  };
}

// The event stream: `?ticket=` (an EventSource cannot send a header) → the owner it was issued
// to, if it is valid for this session; a request without one is authenticated as any other. A
// ticket that is given must be good, with keys or without, and a key is never taken from the URL.
Authenticator ticket_authenticator(std::shared_ptr<ReadTickets> tickets, Authenticator otherwise) {
  return [tickets = std::move(tickets), otherwise = std::move(otherwise)](Request& request) {
    const std::optional<std::string> ticket = request.query_param("ticket");
    if (!ticket) {
      if (otherwise) otherwise(request);
      return;
    }
    const std::optional<std::string> owner = tickets->owner_for(*ticket, request.path_params[0]);
    if (!owner) throw unauthorized();
    request.owner = *owner;
  };
}

Response metrics_text(const Metrics& metrics, service::SessionService& sessions,
                      const EventStreams& streams) {
  Response response;
  response.content_type = "text/plain; version=0.0.4";
  response.body = metrics.render() +
                  "# HELP pedonav_sessions_resident Sessions in memory (fed, read or waited on "
                  "within --unload-idle).\n"
                  "# TYPE pedonav_sessions_resident gauge\n"
                  "pedonav_sessions_resident " +
                  std::to_string(sessions.resident_sessions()) +
                  "\n"
                  "# HELP pedonav_event_streams_open Event streams open (each holds a worker).\n"
                  "# TYPE pedonav_event_streams_open gauge\n"
                  "pedonav_event_streams_open " +
                  std::to_string(streams.open_streams()) +
                  "\n"
                  "# HELP pedonav_event_streams_refused_total Event streams refused at a bound "
                  "(429 per ticket or key, 503 in all).\n"
                  "# TYPE pedonav_event_streams_refused_total counter\n"
                  "pedonav_event_streams_refused_total " +
                  std::to_string(streams.refused_streams()) + "\n";
  return response;
}

}  // namespace

void mount_routes(Router& router, const RouteContext& context, std::shared_ptr<ReadTickets> tickets,
                  EventStreamSettings stream_settings) {
  const Authenticator bearer =
      context.keys.empty() ? Authenticator{} : bearer_authenticator(context.keys);
  router.set_authenticator(bearer);
  service::SessionService& sessions = context.sessions;
  Metrics& metrics = context.metrics;
  using SessionHandler = Response (*)(service::SessionService&, const Request&);
  using CountedHandler = Response (*)(service::SessionService&, Metrics&, const Request&);
  const auto on = [&sessions](SessionHandler handle) {
    return [&sessions, handle](const Request& request) { return handle(sessions, request); };
  };
  const auto counted = [&sessions, &metrics](CountedHandler handle) {
    return [&sessions, &metrics, handle](const Request& request) {
      return handle(sessions, metrics, request);
    };
  };
  using PushHandler = Response (*)(service::PushService&, const Request&);
  const auto pushing = [&push = context.push](PushHandler handle) {
    return [&push, handle](const Request& request) { return handle(push, request); };
  };
  using TicketHandler = Response (*)(service::SessionService&, ReadTickets&, const Request&);
  const auto ticketing = [&sessions, tickets](TicketHandler handle) {
    return [&sessions, tickets, handle](const Request& request) {
      return handle(sessions, *tickets, request);
    };
  };
  constexpr bool kPublic = true;
  const auto streams = std::make_shared<EventStreams>(stream_settings);

  router.add(
      "GET", "/livez",
      [](const Request&) {
        return json_response(200, {{"status", "ok"}});
      },
      kPublic);
  router.add(
      "GET", "/readyz",
      [ready = context.ready](const Request&) {
        const bool ok = ready();
        return json_response(ok ? 200 : 503, {{"status", ok ? "ready" : "storage unavailable"}});
      },
      kPublic);
  router.add(
      "GET", "/metrics",
      [&metrics, &sessions, streams](const Request&) {
        return metrics_text(metrics, sessions, *streams);
      },
      kPublic);
  router.add(
      "GET", "/v1/openapi.json",
      [](const Request&) { return Response::json(200, openapi_document()); }, kPublic);

  router.add("POST", "/v1/sessions", counted(create_session));
  router.add("GET", "/v1/sessions", on(list_sessions));
  router.add("PUT", kSessionPath, counted(put_session));
  router.add("GET", kSessionPath, on(get_session));
  router.add("PATCH", kSessionPath, on(patch_session));
  router.add("DELETE", kSessionPath, on(delete_session));
  router.add("POST", kSessionPath + "/batches", counted(post_batch));
  router.add("POST", kSessionPath + "/recording", on(post_recording));
  router.add("POST", kSessionPath + "/end", on(end_session));
  router.add("GET", kSessionPath + "/steps", on(get_steps));
  router.add("GET", kSessionPath + "/trajectory", on(get_trajectory));
  router.add("GET", kSessionPath + "/track", on(get_track));
  router.add("GET", kSessionPath + "/signal", on(get_signal));
  router.add("GET", kSessionPath + "/summary", on(get_summary));
  router.add(
      "GET", kSessionPath + "/events",
      [&sessions, streams](const Request& request) {
        return get_events(sessions, *streams, request);
      },
      ticket_authenticator(tickets, bearer));
  router.add("POST", kSessionPath + "/events/ticket", ticketing(post_events_ticket));
  router.add("POST", kSessionPath + "/step-length", on(post_step_length));
  router.add("GET", kDevicePath, on(get_device));
  router.add("PUT", kDevicePath + "/calibration", on(put_device_calibration));
  router.add("POST", kDevicePath + "/calibration/estimate", on(estimate_device_calibration));
  router.add("POST", "/v1/push-tokens", pushing(create_push_token));
  router.add("GET", "/v1/push-tokens", pushing(list_push_tokens));
  router.add("DELETE", kPushTokenPath, pushing(revoke_push_token));
  router.add("POST", kSensorLoggerPushPath, pushing(push_sensorlogger), kPublic);
}

}  // namespace pedonav::api
