#include "api/routes.h"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>

#include "api/csv_importer.h"
#include "api/import_error.h"
#include "api/importers.h"
#include "api/problem.h"
#include "api/summary_json.h"
#include "api/track_json.h"
#include "api/utf8.h"

namespace pedonav::api {
namespace {

constexpr std::size_t kDefaultPageLimit = 1000;
constexpr std::size_t kMaxPageLimit = 10'000;
constexpr auto kEventWait = std::chrono::seconds(15);
constexpr std::int64_t kSignalDefaultWindowNs = 10'000'000'000;
constexpr std::int64_t kSignalMaxWindowNs = 120'000'000'000;
const std::string kSessionPath = "/v1/sessions/([A-Za-z0-9_-]{1,64})";
const std::string kDevicePath = "/v1/devices/([A-Za-z0-9_.:-]{1,128})";

std::uint64_t query_uint(const Request& request, const std::string& name, std::uint64_t fallback,
                         std::uint64_t max) {
  const std::optional<std::string> text = request.query_param(name);
  if (!text) return fallback;
  std::uint64_t value = 0;
  const auto [end, error] = std::from_chars(text->data(), text->data() + text->size(), value);
  if (error != std::errc() || end != text->data() + text->size() || value > max) {
    throw bad_request("query parameter " + name + ": expected an integer from 0 to " +
                      std::to_string(max));
  }
  return value;
}

// JSON endpoints take only application/json (or an application/...+json type). Every form a web
// page can post cross-site without a CORS preflight is text/plain, form-urlencoded or multipart,
// so a page a user opens cannot write to a pedonav that runs without keys on their machine. A
// request without a body needs no Content-Type (`curl -X POST URL`).
void require_json(const Request& request) {
  const std::string& type = request.content_type;
  if (type.empty() && request.body.empty()) return;
  if (type == "application/json" || (type.starts_with("application/") && type.ends_with("+json"))) {
    return;
  }
  throw ApiError(415, "Unsupported Media Type",
                 "send the body as Content-Type: application/json" +
                     (type.empty() ? std::string(" (none was given)") : " (got " + type + ")"));
}

nlohmann::json parse_body(const Request& request) {
  require_json(request);
  if (request.body.empty()) throw bad_request("expected a JSON body");
  return nlohmann::json::parse(request.body);
}

// Creating a session needs no fields: an empty body means all defaults.
nlohmann::json parse_optional_body(const Request& request) {
  require_json(request);
  return request.body.empty() ? nlohmann::json::object() : parse_body(request);
}

Response json_response(int status, const nlohmann::json& body, const std::string& session_id = "") {
  Response response = Response::json(status, to_json_text(body));
  response.session_id = session_id;
  return response;
}

std::string format_of(const Request& request) {
  if (const std::optional<std::string> format = request.query_param("format")) return *format;
  const std::string accept = request.header("accept").value_or("");
  if (accept.find("application/geo+json") != std::string::npos) return "geojson";
  if (accept.find("text/csv") != std::string::npos) return "csv";
  return "json";
}

// Local metres (x right, y along the initial forward direction) → WGS84 around the anchor, on a
// local tangent plane: exact to centimetres over the few kilometres of a walk.
std::array<double, 2> to_lon_lat(const Anchor& anchor, const Eigen::Vector2d& local_m) {
  constexpr double kEarthRadiusM = 6'371'008.8;
  const double heading_rad = anchor.heading_deg * std::numbers::pi / 180.0;
  const double north_m = local_m.y() * std::cos(heading_rad) - local_m.x() * std::sin(heading_rad);
  const double east_m = local_m.y() * std::sin(heading_rad) + local_m.x() * std::cos(heading_rad);
  const double lat0_rad = anchor.lat_deg * std::numbers::pi / 180.0;
  return {anchor.lon_deg + east_m / (kEarthRadiusM * std::cos(lat0_rad)) * 180.0 / std::numbers::pi,
          anchor.lat_deg + north_m / kEarthRadiusM * 180.0 / std::numbers::pi};
}

Response trajectory_response(const std::string& id, const std::vector<core::Step>& steps,
                             std::uint64_t since, std::size_t limit, const std::string& format,
                             const std::optional<Anchor>& anchor) {
  const std::uint64_t next_since = steps.empty() ? since : steps.back().index + 1;
  const bool more = steps.size() == limit;
  if (format == "csv") {
    std::string csv = "index,t_ns,x_m,y_m,heading_rad\n";
    char line[160];
    for (const core::Step& step : steps) {
      std::snprintf(line, sizeof line, "%llu,%lld,%.4f,%.4f,%.6f\n",
                    static_cast<unsigned long long>(step.index), static_cast<long long>(step.t_ns),
                    step.position_m.x(), step.position_m.y(), step.heading_rad);
      csv += line;
    }
    Response response;
    response.content_type = "text/csv";
    response.body = std::move(csv);
    response.session_id = id;
    return response;
  }
  if (format == "geojson") {
    if (!anchor) {
      throw conflict("session " + id + " has no anchor (settings.anchor): GeoJSON needs one");
    }
    nlohmann::json line = nlohmann::json::array();
    if (since == 0) {
      const std::array<double, 2> start = to_lon_lat(*anchor, Eigen::Vector2d::Zero());
      line.push_back({start[0], start[1]});
    }
    nlohmann::json times = nlohmann::json::array();
    for (const core::Step& step : steps) {
      const std::array<double, 2> point = to_lon_lat(*anchor, step.position_m);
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
  if (format != "json") throw bad_request("query parameter format: expected json, geojson or csv");
  nlohmann::json points = nlohmann::json::array();
  for (const core::Step& step : steps) {
    points.push_back({{"index", step.index},
                      {"t_ns", step.t_ns},
                      {"x_m", step.position_m.x()},
                      {"y_m", step.position_m.y()},
                      {"heading_rad", step.heading_rad}});
  }
  return json_response(200,
                       {{"session_id", id},
                        {"frame", "local"},
                        {"origin_m", {{"x", 0.0}, {"y", 0.0}}},
                        {"since", since},
                        {"next_since", next_since},
                        {"more", more},
                        {"points", points}},
                       id);
}

// A recording in one of the other formats (an ilc or ipin log, a Sensor Logger or phyphox export
// as ZIP or CSV), `format` or detected from the content, read from the file the upload was spooled
// to; errors name it "recording".
std::vector<core::Sample> import_recording_file(const std::filesystem::path& path,
                                                const std::string& format) {
  const auto readable = [&path](const ImportError& error) {
    std::string file = error.file();
    if (file.starts_with(path.string())) file = "recording" + file.substr(path.string().size());
    return file + (error.line() > 0 ? ":" + std::to_string(error.line()) : "") + ": " +
           error.reason();
  };
  try {
    ImportRequest import;
    if (format == "auto") {
      import.format = detect_format(path.string());
    } else if (const std::optional<Format> named = parse_format(format)) {
      import.format = *named;
    } else {
      throw bad_request(
          "query parameter format: expected auto, csv, ilc, ipin, sensorlogger or "
          "phyphox");
    }
    if (import.format == Format::kCsv) {  // one CSV file: the accelerometer
      import.accelerometer = path.string();
    } else {
      import.input = path.string();
    }
    return import_recording(import).samples;
  } catch (const ImportError& error) {
    throw unprocessable(readable(error), "");
  }
}

std::vector<core::Sample> import_upload(const Request& request) {
  CsvOptions options;
  if (const auto columns = request.query_param("columns")) options.columns = *columns;
  if (const auto unit = request.query_param("time_unit")) {
    options.time_unit = parse_time_unit(*unit);
    if (!options.time_unit)
      throw bad_request("query parameter time_unit: expected s, ms, us or ns");
  }
  options.skip_lines = query_uint(request, "skip_lines", 0, 1'000'000);
  const auto read = [&](const std::string& name, std::istream& in, core::Sensor sensor) {
    try {
      return read_csv_stream(in, name, sensor, options).samples;
    } catch (const ImportError& error) {
      throw unprocessable(error.what(), "");
    }
  };
  const auto read_part = [&](const std::string& name, const UploadedFile& part,
                             core::Sensor sensor) {
    std::ifstream in(part.path, std::ios::binary);
    return read(name, in, sensor);
  };
  std::vector<core::Sample> samples;
  if (request.content_type == "multipart/form-data") {
    if (const auto file = request.files.find("recording"); file != request.files.end()) {
      return import_recording_file(file->second.path,
                                   request.query_param("format").value_or("auto"));
    }
    const auto accel = request.files.find("accelerometer");
    if (accel == request.files.end()) {
      throw bad_request(
          "multipart upload needs an 'accelerometer' part (and optionally 'gyroscope'), or one "
          "'recording' part in another format (ilc, ipin, sensorlogger ZIP, phyphox)");
    }
    samples = read_part("accelerometer", accel->second, core::Sensor::kAccelerometer);
    if (const auto gyro = request.files.find("gyroscope"); gyro != request.files.end()) {
      const std::vector<core::Sample> gyro_samples =
          read_part("gyroscope", gyro->second, core::Sensor::kGyroscope);
      samples.insert(samples.end(), gyro_samples.begin(), gyro_samples.end());
    }
    return samples;
  }
  const std::string format = request.query_param("format").value_or("");
  if (format != "csv") {
    throw bad_request(
        "upload a recording as multipart/form-data (accelerometer, gyroscope parts) or as a body "
        "with ?format=csv (accelerometer only)");
  }
  std::istringstream body(request.body);
  return read("body", body, core::Sensor::kAccelerometer);
}

Response events_response(SessionService& sessions, const Request& request) {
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
  Response response;
  response.content_type = "text/event-stream";
  response.session_id = id;
  response.headers.emplace_back("Cache-Control", "no-cache");
  response.stream = [&sessions, owner, id, since](const StreamWriter& write) {
    std::uint64_t next = since;
    if (!write("retry: 2000\n\n")) return;
    try {
      while (!sessions.is_shutting_down()) {
        const StepUpdate update = sessions.wait_for_steps(owner, id, next, kEventWait);
        for (const core::Step& step : update.steps) {
          const std::string event = "id: " + std::to_string(step.index) +
                                    "\nevent: step\ndata: " + step_to_json(step).dump() + "\n\n";
          if (!write(event)) return;
          next = step.index + 1;
        }
        if (update.ended && update.steps.empty()) {
          write("event: end\ndata: {}\n\n");
          return;
        }
        if (update.steps.empty() && !write(": keep-alive\n\n")) return;
      }
    } catch (const std::exception&) {
      write("event: end\ndata: {}\n\n");  // the session was deleted or the store failed
    }
  };
  return response;
}

}  // namespace

void mount_routes(Router& router, const RouteContext& context) {
  SessionService& sessions = context.sessions;
  Metrics& metrics = context.metrics;
  if (!context.keys.empty()) {
    const ApiKeys& keys = context.keys;
    router.set_authenticator([&keys](Request& request) {
      const std::string authorization = request.header("authorization").value_or("");
      constexpr std::string_view kBearer = "Bearer ";
      const std::optional<std::string> owner =
          authorization.starts_with(kBearer) ? keys.owner_for(authorization.substr(kBearer.size()))
                                             : std::nullopt;
      if (!owner) throw ApiError(401, "Unauthorized", "send Authorization: Bearer <API key>");
      request.owner = *owner;
    });
  }

  router.add(
      "GET", "/livez",
      [](const Request&) {
        return json_response(200, {{"status", "ok"}});
      },
      true);
  router.add(
      "GET", "/readyz",
      [ready = context.ready](const Request&) {
        const bool ok = ready();
        return json_response(ok ? 200 : 503, {{"status", ok ? "ready" : "storage unavailable"}});
      },
      true);
  router.add(
      "GET", "/metrics",
      [&metrics](const Request&) {
        Response response;
        response.content_type = "text/plain; version=0.0.4";
        response.body = metrics.render();
        return response;
      },
      true);
  router.add(
      "GET", "/v1/openapi.json",
      [](const Request&) { return Response::json(200, openapi_document()); }, true);

  router.add("POST", "/v1/sessions", [&sessions, &metrics](const Request& request) {
    auto [status, session] =
        sessions.create_session(request.owner, parse_optional_body(request), std::nullopt);
    metrics.record_session_created();
    Response response = json_response(status, session, session["id"]);
    response.headers.emplace_back("Location", "/v1/sessions/" + session["id"].get<std::string>());
    return response;
  });
  router.add("GET", "/v1/sessions", [&sessions](const Request& request) {
    const std::size_t limit = query_uint(request, "limit", 50, 500);
    return json_response(200, sessions.list_sessions(request.owner, limit == 0 ? 50 : limit,
                                                     request.query_param("cursor")));
  });
  router.add("PUT", kSessionPath, [&sessions, &metrics](const Request& request) {
    auto [status, session] = sessions.create_session(request.owner, parse_optional_body(request),
                                                     request.path_params[0]);
    if (status == 201) metrics.record_session_created();
    return json_response(status, session, request.path_params[0]);
  });
  router.add("GET", kSessionPath, [&sessions](const Request& request) {
    return json_response(200, sessions.get_session(request.owner, request.path_params[0]),
                         request.path_params[0]);
  });
  router.add("PATCH", kSessionPath, [&sessions](const Request& request) {
    return json_response(
        200, sessions.reprocess(request.owner, request.path_params[0], parse_body(request)),
        request.path_params[0]);
  });
  router.add("DELETE", kSessionPath, [&sessions](const Request& request) {
    sessions.delete_session(request.owner, request.path_params[0]);
    Response response;
    response.status = 204;
    response.content_type.clear();
    response.session_id = request.path_params[0];
    return response;
  });
  router.add("POST", kSessionPath + "/batches", [&sessions, &metrics](const Request& request) {
    require_json(request);
    const nlohmann::json ack =
        sessions.ingest_batch(request.owner, request.path_params[0], request.body);
    if (!ack["duplicate"].get<bool>())
      metrics.record_batch(ack["accepted_samples"].get<std::uint64_t>());
    return json_response(200, ack, request.path_params[0]);
  });
  router.add("POST", kSessionPath + "/recording", [&sessions](const Request& request) {
    return json_response(
        200,
        sessions.upload_recording(request.owner, request.path_params[0], import_upload(request)),
        request.path_params[0]);
  });
  router.add("POST", kSessionPath + "/end", [&sessions](const Request& request) {
    return json_response(200, sessions.end_session(request.owner, request.path_params[0]),
                         request.path_params[0]);
  });
  router.add("GET", kSessionPath + "/steps", [&sessions](const Request& request) {
    const std::string& id = request.path_params[0];
    const std::uint64_t since = query_uint(request, "since", 0, UINT64_MAX / 2);
    const std::size_t limit = query_uint(request, "limit", kDefaultPageLimit, kMaxPageLimit);
    const std::vector<core::Step> steps = sessions.steps(request.owner, id, since, limit);
    nlohmann::json items = nlohmann::json::array();
    for (const core::Step& step : steps) items.push_back(step_to_json(step));
    return json_response(200,
                         {{"session_id", id},
                          {"since", since},
                          {"next_since", steps.empty() ? since : steps.back().index + 1},
                          {"more", steps.size() == limit},
                          {"steps", items}},
                         id);
  });
  router.add("GET", kSessionPath + "/trajectory", [&sessions](const Request& request) {
    const std::string& id = request.path_params[0];
    const std::string format = format_of(request);
    const std::uint64_t since = query_uint(request, "since", 0, UINT64_MAX / 2);
    const std::size_t limit = query_uint(request, "limit", kMaxPageLimit, kMaxPageLimit);
    const std::optional<Anchor> anchor =
        format == "geojson" ? sessions.anchor(request.owner, id) : std::nullopt;
    return trajectory_response(id, sessions.steps(request.owner, id, since, limit), since, limit,
                               format, anchor);
  });
  router.add("GET", kSessionPath + "/track", [&sessions](const Request& request) {
    const std::string& id = request.path_params[0];
    // Without since_t_ns from the beginning, including a point at t_ns = 0.
    const std::int64_t since_t_ns =
        request.query_param("since_t_ns")
            ? static_cast<std::int64_t>(
                  query_uint(request, "since_t_ns", 0, static_cast<std::uint64_t>(INT64_MAX)))
            : INT64_MIN;
    const std::size_t limit = query_uint(request, "limit", kMaxPageLimit, kMaxPageLimit);
    const std::vector<core::TrackPoint> track =
        sessions.track(request.owner, id, since_t_ns, limit);
    const std::int64_t next_since_t_ns =
        track.empty() ? std::max<std::int64_t>(since_t_ns, 0) : track.back().t_ns;
    Response response =
        Response::json(200, track_page_json(id, next_since_t_ns, track.size() == limit, track));
    response.session_id = id;
    return response;
  });
  router.add("GET", kSessionPath + "/signal", [&sessions](const Request& request) {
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
    return json_response(
        200, sessions.signal(request.owner, id, from_t_ns, to_t_ns, kSignalDefaultWindowNs), id);
  });
  router.add("GET", kSessionPath + "/summary", [&sessions](const Request& request) {
    return json_response(200, sessions.summary(request.owner, request.path_params[0]),
                         request.path_params[0]);
  });
  router.add("GET", kSessionPath + "/events",
             [&sessions](const Request& request) { return events_response(sessions, request); });
  router.add("POST", kSessionPath + "/step-length", [&sessions](const Request& request) {
    return json_response(
        200,
        sessions.calibrate_step_length(request.owner, request.path_params[0], parse_body(request)),
        request.path_params[0]);
  });
  router.add("GET", kDevicePath, [&sessions](const Request& request) {
    return json_response(200, sessions.get_device(request.owner, request.path_params[0]));
  });
  router.add("PUT", kDevicePath + "/calibration", [&sessions](const Request& request) {
    return json_response(200, sessions.put_device_calibration(request.owner, request.path_params[0],
                                                              parse_body(request)));
  });
  router.add("POST", kDevicePath + "/calibration/estimate", [&sessions](const Request& request) {
    require_json(request);
    const bool store = request.query_param("store").value_or("true") != "false";
    return json_response(200, sessions.estimate_device_calibration(
                                  request.owner, request.path_params[0], request.body, store));
  });
}

}  // namespace pedonav::api
