#include "api/upload_handlers.h"

#include "api/handler_support.h"
#include "api/problem.h"
#include "api/session_json.h"
#include "formats/csv_importer.h"
#include "formats/import_error.h"
#include "formats/importers.h"
#include "formats/json_members.h"
#include "formats/plausibility.h"
#include "formats/utf8.h"

namespace pedonav::api {
namespace {

// A recording in one of the other formats (an ilc or ipin log, a Sensor Logger or phyphox export
// as ZIP or CSV), `format` or detected from the content, read from the part's bytes; errors name
// it "recording".
std::vector<core::Sample> import_recording_file(const UploadedFile& part,
                                                const std::string& format) {
  const formats::Source source{part.content, "recording"};
  try {
    formats::SourceRequest import;
    if (format == "auto") {
      import.format = formats::detect_format(source);
    } else if (const std::optional<formats::Format> named = formats::parse_format(format)) {
      import.format = *named;
    } else {
      throw bad_request(
          "query parameter format: expected auto, csv, ilc, ipin, sensorlogger or "
          "phyphox");
    }
    if (import.format == formats::Format::kCsv) {  // one CSV file: the accelerometer
      import.accelerometer = source;
    } else {
      import.input = source;
    }
    return formats::import_recording(import).samples;
  } catch (const formats::ImportError& error) {
    throw unprocessable(error.what(), "");
  }
}

std::vector<core::Sample> import_upload(const Request& request) {
  formats::CsvOptions options;
  if (const auto columns = request.query_param("columns")) options.columns = *columns;
  if (const auto unit = request.query_param("time_unit")) {
    options.time_unit = formats::parse_time_unit(*unit);
    if (!options.time_unit)
      throw bad_request("query parameter time_unit: expected s, ms, us or ns");
  }
  formats::CsvOptions gyro_options = options;
  options.skip_lines = query_uint(request, "skip_lines", 0, 1'000'000);
  gyro_options.skip_lines = query_uint(request, "gyroscope_skip_lines", 0, 1'000'000);
  const auto read = [&](const formats::Source& source, core::Sensor sensor) {
    try {
      std::vector<core::Sample> samples =
          formats::read_csv(source, sensor,
                            sensor == core::Sensor::kGyroscope ? gyro_options : options)
              .samples;
      formats::check_units(samples, source.name);  // what it converted is not reported here (yet)
      return samples;
    } catch (const formats::ImportError& error) {
      throw unprocessable(error.what(), "");
    }
  };
  std::vector<core::Sample> samples;
  if (request.content_type == "multipart/form-data") {
    if (const auto file = request.files.find("recording"); file != request.files.end()) {
      return import_recording_file(file->second, request.query_param("format").value_or("auto"));
    }
    const auto accel = request.files.find("accelerometer");
    if (accel == request.files.end()) {
      throw bad_request(
          "multipart upload needs an 'accelerometer' part (and optionally 'gyroscope'), or one "
          "'recording' part in another format (ilc, ipin, sensorlogger ZIP, phyphox)");
    }
    samples = read({accel->second.content, "accelerometer"}, core::Sensor::kAccelerometer);
    if (const auto gyro = request.files.find("gyroscope"); gyro != request.files.end()) {
      const std::vector<core::Sample> gyro_samples =
          read({gyro->second.content, "gyroscope"}, core::Sensor::kGyroscope);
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
  return read({request.body, "body"}, core::Sensor::kAccelerometer);
}

// The acknowledgement as the API sends it, the same fields for a retried (duplicate) batch.
// Written straight into the body (formats/json_members.h), members in nlohmann's order: it is
// one per batch.
std::string ack_json_text(const service::IngestAck& ack) {
  constexpr std::size_t kTypicalBytes = 256;  // no missing seqs, no warnings: ~230
  return formats::json_object_text(kTypicalBytes, [&](formats::JsonMembers& members) {
    members.number("accepted_samples", ack.accepted_samples);
    members.number("distance_m", ack.distance_m);
    members.boolean("duplicate", ack.duplicate);
    members.number("duplicate_timestamps", ack.duplicate_timestamps);
    members.number("late_samples", ack.late_samples);
    members.number("missing_count", ack.missing_count);
    formats::append_json_numbers<std::int64_t>(members.key("missing_seqs"), ack.missing_seqs);
    members.number("new_steps", ack.new_steps);
    {
      formats::JsonMembers position(members.key("position_m"));
      position.number("x", ack.position_m.x());
      position.number("y", ack.position_m.y());
    }
    members.number("seq", ack.seq);
    members.number("steps", ack.steps);
    members.key("warnings") += formats::to_json_text(ack.warnings);  // free text, escaped
  });
}

// A batch comes as JSON, or as the same document in MessagePack or CBOR. Neither binary type is one
// a web page may post cross-site without a preflight, so require_json's reasoning holds for them.
formats::BatchEncoding batch_encoding(const Request& request) {
  const std::string& type = request.content_type;
  if (type == "application/msgpack" || type == "application/x-msgpack" ||
      type == "application/vnd.msgpack") {
    return formats::BatchEncoding::kMessagePack;
  }
  if (type == "application/cbor") return formats::BatchEncoding::kCbor;
  if (type.empty() || type == "application/json" ||
      (type.starts_with("application/") && type.ends_with("+json"))) {
    require_json(request);
    return formats::BatchEncoding::kJson;
  }
  throw ApiError(415, "Unsupported Media Type",
                 "send the batch as Content-Type: application/json, application/msgpack or "
                 "application/cbor (got " +
                     type + ")");
}

}  // namespace

Response post_batch(service::SessionService& sessions, Metrics& metrics, const Request& request) {
  const service::IngestAck ack = sessions.ingest_batch(request.owner, request.path_params[0],
                                                       request.body, batch_encoding(request));
  if (!ack.duplicate) metrics.record_batch(ack.accepted_samples);
  Response response = Response::json(200, ack_json_text(ack));
  response.session_id = request.path_params[0];
  return response;
}

Response post_recording(service::SessionService& sessions, const Request& request) {
  return json_response(200,
                       session_to_json(sessions.upload_recording(
                           request.owner, request.path_params[0], import_upload(request))),
                       request.path_params[0]);
}

}  // namespace pedonav::api
