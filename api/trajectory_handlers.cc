#include "api/trajectory_handlers.h"

#include <charconv>
#include <cmath>
#include <numbers>
#include <variant>

#include "api/handler_support.h"
#include "api/problem.h"
#include "api/session_json.h"
#include "formats/csv_writer.h"
#include "formats/local_frame.h"
#include "formats/summary_json.h"
#include "formats/text_fields.h"
#include "formats/track_json.h"
#include "service/service_error.h"

namespace pedonav::api {
namespace {

constexpr std::size_t kDefaultPageLimit = 1000;
constexpr std::size_t kMaxPageLimit = 10'000;
constexpr auto kEventWait = std::chrono::seconds(15);  // a stream's silence between keep-alives
// How soon a stream whose client has gone ends, freeing its worker and its EventStreams slot
// (it used to last until its next keep-alive failed: 15 to 30 s).
constexpr auto kHangUpCheck = std::chrono::seconds(1);
constexpr std::int64_t kSignalDefaultWindowNs = 10'000'000'000;
constexpr std::int64_t kSignalMaxWindowNs = 120'000'000'000;

std::string format_of(const Request& request) {
  if (const std::optional<std::string> format = request.query_param("format")) return *format;
  const std::string accept = request.header("accept").value_or("");
  if (accept.find("application/geo+json") != std::string::npos) return "geojson";
  if (accept.find("text/csv") != std::string::npos) return "csv";
  return "json";
}

// Local metres (x right, y along the initial forward direction) → [longitude, latitude] in WGS84
// degrees, turned by the anchor's heading onto the tangent plane at the anchor.
std::array<double, 2> to_lon_lat(const service::Anchor& anchor, const Eigen::Vector2d& local_m) {
  const double heading_rad = anchor.heading_deg * std::numbers::pi / 180.0;
  const Eigen::Vector2d east_north_m(
      local_m.y() * std::sin(heading_rad) + local_m.x() * std::cos(heading_rad),
      local_m.y() * std::cos(heading_rad) - local_m.x() * std::sin(heading_rad));
  const Eigen::Vector2d lat_lon = formats::LocalTangentFrame(anchor.lat_deg, anchor.lon_deg)
                                      .latitude_longitude_deg(east_north_m);
  return {lat_lon.y(), lat_lon.x()};
}

Response trajectory_csv(const std::string& id, const std::vector<core::Step>& steps) {
  Response response;
  response.content_type = "text/csv";
  response.body = formats::trajectory_csv(steps);
  response.session_id = id;
  return response;
}

Response trajectory_geojson(const std::string& id, const std::vector<core::Step>& steps,
                            std::uint64_t since, std::uint64_t next_since, bool more,
                            const service::Anchor& anchor) {
  nlohmann::json line = nlohmann::json::array();
  if (since == 0) {
    const std::array<double, 2> start = to_lon_lat(anchor, Eigen::Vector2d::Zero());
    line.push_back({start[0], start[1]});
  }
  nlohmann::json times = nlohmann::json::array();
  for (const core::Step& step : steps) {
    const std::array<double, 2> point = to_lon_lat(anchor, step.position_m);
    line.push_back({point[0], point[1]});
    times.push_back(step.t_ns);
  }
  const nlohmann::json body = {{"type", "FeatureCollection"},
                               {"features",
                                {{{"type", "Feature"},
                                  {"geometry", {{"type", "LineString"}, {"coordinates", line}}},
                                  {"properties",
                                   {{"session_id", id},
                                    {"since", since},
                                    {"next_since", next_since},
                                    {"step_t_ns", times},
                                    {"more", more}}}}}}};
  Response response = json_response(200, body, id);
  response.content_type = "application/geo+json";
  return response;
}

}  // namespace

Response get_steps(service::SessionService& sessions, const Request& request) {
  const std::string& id = request.path_params[0];
  const std::uint64_t since = query_uint(request, "since", 0, UINT64_MAX / 2);
  const std::size_t limit = query_limit(request, kDefaultPageLimit, kMaxPageLimit);
  std::vector<core::Step> steps = sessions.steps(request.owner, id, since, limit + 1);
  const bool more = steps.size() > limit;  // one beyond the page: there is a next one
  steps.resize(std::min(steps.size(), limit));
  nlohmann::json items = nlohmann::json::array();
  for (const core::Step& step : steps) items.push_back(formats::step_to_json(step));
  return json_response(200,
                       {{"session_id", id},
                        {"since", since},
                        {"next_since", steps.empty() ? since : steps.back().index + 1},
                        {"more", more},
                        {"steps", items}},
                       id);
}

Response get_trajectory(service::SessionService& sessions, const Request& request) {
  const std::string& id = request.path_params[0];
  const std::string format = format_of(request);
  if (format != "json" && format != "geojson" && format != "csv") {
    throw bad_request("query parameter format: expected json, geojson or csv");
  }
  const std::uint64_t since = query_uint(request, "since", 0, UINT64_MAX / 2);
  const std::size_t limit = query_limit(request, kMaxPageLimit, kMaxPageLimit);
  if (format == "json") {
    Response response =
        Response::json(200, sessions.trajectory_json(request.owner, id, since, limit));
    response.session_id = id;
    return response;
  }
  std::optional<service::Anchor> anchor;
  if (format == "geojson") {
    anchor = sessions.anchor(request.owner, id);
    if (!anchor) {
      throw conflict("session " + id + " has no anchor (settings.anchor): GeoJSON needs one");
    }
  }
  std::vector<core::Step> steps = sessions.steps(request.owner, id, since, limit + 1);
  const bool more = steps.size() > limit;
  steps.resize(std::min(steps.size(), limit));
  const std::uint64_t next_since = steps.empty() ? since : steps.back().index + 1;
  if (format == "csv") return trajectory_csv(id, steps);
  return trajectory_geojson(id, steps, since, next_since, more, *anchor);
}

Response get_track(service::SessionService& sessions, const Request& request) {
  const std::string& id = request.path_params[0];
  // Without since_t_ns from the beginning, including a point at t_ns = 0.
  const std::int64_t since_t_ns =
      request.query_param("since_t_ns")
          ? static_cast<std::int64_t>(
                query_uint(request, "since_t_ns", 0, static_cast<std::uint64_t>(INT64_MAX)))
          : INT64_MIN;
  const std::size_t limit = query_limit(request, kMaxPageLimit, kMaxPageLimit);
  std::vector<core::TrackPoint> track = sessions.track(request.owner, id, since_t_ns, limit + 1);
  const bool more = track.size() > limit;
  track.resize(std::min(track.size(), limit));
  const std::int64_t next_since_t_ns =
      track.empty() ? std::max<std::int64_t>(since_t_ns, 0) : track.back().t_ns;
  Response response =
      Response::json(200, formats::track_page_json(id, next_since_t_ns, more, track));
  response.session_id = id;
  return response;
}

Response get_signal(service::SessionService& sessions, const Request& request) {
  const std::string& id = request.path_params[0];
  const auto time_param = [&request](const std::string& name) -> std::optional<std::int64_t> {
    if (!request.query_param(name)) return std::nullopt;
    return static_cast<std::int64_t>(
        query_uint(request, name, 0, static_cast<std::uint64_t>(INT64_MAX)));
  };
  const std::optional<std::int64_t> from_t_ns = time_param("from_t_ns");
  const std::optional<std::int64_t> to_t_ns = time_param("to_t_ns");
  if (to_t_ns && from_t_ns &&
      (*to_t_ns < *from_t_ns || *to_t_ns - *from_t_ns > kSignalMaxWindowNs)) {
    throw bad_request("query parameters from_t_ns, to_t_ns: expected a window of 0 to " +
                      std::to_string(kSignalMaxWindowNs / 1'000'000'000) + " s");
  }
  if (to_t_ns && !from_t_ns) throw bad_request("query parameter to_t_ns needs from_t_ns");
  return json_response(200,
                       signal_to_json(sessions.signal(request.owner, id, from_t_ns, to_t_ns,
                                                      kSignalDefaultWindowNs)),
                       id);
}

Response get_events(service::SessionService& sessions, EventStreams& streams,
                    const Request& request) {
  const std::string owner = request.owner;
  const std::string id = request.path_params[0];
  sessions.get_session(owner, id);  // 404 before the stream starts
  std::uint64_t since = query_uint(request, "since", 0, UINT64_MAX / 2);
  if (const std::optional<std::string> last = request.header("last-event-id")) {
    std::uint64_t last_index = 0;
    const auto [end, error] =
        std::from_chars(last->data(), last->data() + last->size(), last_index);
    if (error == std::errc() && end == last->data() + last->size()) since = last_index + 1;
  }
  // The generation of the steps the client has (a reset event's), when it reconnects after one.
  std::optional<std::uint64_t> generation;
  if (request.query_param("generation")) {
    generation = query_uint(request, "generation", 0, UINT64_MAX / 2);
  }
  std::variant<EventStreams::Slot, Response> admitted =
      streams.open(owner, request.query_param("ticket"), request.path);
  if (Response* refused = std::get_if<Response>(&admitted)) {
    refused->session_id = id;
    return std::move(*refused);
  }
  Response response;
  response.content_type = "text/event-stream";
  response.session_id = id;
  response.headers.emplace_back("Cache-Control", "no-cache");
  response.stream = [&sessions, owner, id, since, generation,
                     slot = std::get<EventStreams::Slot>(std::move(admitted))](
                        const StreamWriter& write) mutable {
    std::uint64_t next = since;
    if (!write("retry: 2000\n\n")) return;
    auto written_at = std::chrono::steady_clock::now();
    try {
      while (!sessions.is_shutting_down()) {
        const bool generation_known = generation.has_value();
        const service::StepUpdate update =
            sessions.wait_for_steps(owner, id, next, kHangUpCheck, generation);
        generation = update.generation;
        if (!generation_known) {
          // The generation of the steps this stream sends: the client's ?generation= when it
          // reconnects, so that a recomputation while it was away is reset.
          const std::string event =
              "event: generation\ndata: " + nlohmann::json({{"generation", *generation}}).dump() +
              "\n\n";
          if (!write(event)) return;
        }
        if (update.reset_from_index) {
          // Steps already sent were recomputed (a gap filled, a reprocess): the client drops its
          // steps from this index on, and they come again.
          next = *update.reset_from_index;
          const std::string event =
              "event: reset\ndata: " +
              nlohmann::json({{"from_index", next}, {"generation", *generation}}).dump() + "\n\n";
          if (!write(event)) return;
          written_at = std::chrono::steady_clock::now();
          continue;
        }
        if (!update.steps.empty()) written_at = std::chrono::steady_clock::now();
        for (const core::Step& step : update.steps) {
          const std::string event = "id: " + std::to_string(step.index) +
                                    "\nevent: step\ndata: " + formats::step_to_json(step).dump() +
                                    "\n\n";
          if (!write(event)) return;
          next = step.index + 1;
        }
        if (update.ended && update.steps.empty()) {
          // A server stopping is not the session's end: the client reconnects, perhaps to the
          // server started again.
          if (!sessions.is_shutting_down()) write("event: end\ndata: {}\n\n");
          return;
        }
        if (update.steps.empty()) {
          if (!write("")) return;  // the client has gone
          if (std::chrono::steady_clock::now() - written_at >= kEventWait) {
            if (!write(": keep-alive\n\n")) return;
            written_at = std::chrono::steady_clock::now();
          }
        }
      }
    } catch (const service::ServiceError& error) {
      // Deleted meanwhile: no step will come. Other failures (the store's) close the stream
      // without an end, and the client reconnects after its backoff.
      if (error.kind() == service::ServiceError::Kind::kNotFound) write("event: end\ndata: {}\n\n");
    } catch (const std::exception&) {
    }
  };
  return response;
}

Response post_events_ticket(service::SessionService& sessions, ReadTickets& tickets,
                            const Request& request) {
  const std::string& id = request.path_params[0];
  sessions.get_session(request.owner, id);  // 404 for an unknown session, or another key's
  Response response = json_response(
      200,
      {{"ticket", tickets.issue(request.owner, id)}, {"expires_in_s", tickets.lifetime().count()}},
      id);
  response.headers.emplace_back("Cache-Control", "no-store");  // a secret, if a short-lived one
  return response;
}

}  // namespace pedonav::api
