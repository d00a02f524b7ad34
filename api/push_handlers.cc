#include "api/push_handlers.h"

#include <optional>

#include "api/handler_support.h"
#include "api/problem.h"

namespace pedonav::api {
namespace {

// Sensor Logger shows the body of a 499 to its user, once per recording.
constexpr int kShownToTheUser = 499;

nlohmann::json token_json(const service::PushToken& token) {
  return {{"id", token.id},
          {"app", token.app},
          {"label", token.label},
          {"created_at_ms", token.created_at_ms},
          {"revoked_at_ms",
           token.revoked_at_ms ? nlohmann::json(*token.revoked_at_ms) : nlohmann::json(nullptr)}};
}

Response refused(const std::string& text) {
  Response response;
  response.status = kShownToTheUser;
  response.content_type = "text/plain; charset=utf-8";
  response.body = text + "\n";
  return response;
}

}  // namespace

Response create_push_token(service::PushService& push, const Request& request) {
  const service::CreatedPushToken created = push.create_token(request.owner, parse_body(request));
  nlohmann::json body = token_json(created.token);
  body["token"] = created.secret;
  body["push_path"] = "/v1/push/sensorlogger/" + created.secret;
  return json_response(201, body);
}

Response list_push_tokens(service::PushService& push, const Request& request) {
  nlohmann::json tokens = nlohmann::json::array();
  for (const service::PushToken& token : push.list_tokens(request.owner)) {
    tokens.push_back(token_json(token));
  }
  return json_response(200, {{"tokens", tokens}});
}

Response revoke_push_token(service::PushService& push, const Request& request) {
  push.revoke_token(request.owner, request.path_params[0]);
  Response response;
  response.status = 204;
  return response;
}

Response push_sensorlogger(service::PushService& push, const Request& request) {
  formats::PushPlatform platform = formats::PushPlatform::kDetect;
  if (const std::optional<std::string> name = request.query_param("platform")) {
    if (*name == "ios") {
      platform = formats::PushPlatform::kIos;
    } else if (*name == "android") {
      platform = formats::PushPlatform::kAndroid;
    } else {
      return refused("pedonav: ?platform=" + *name + " in the push URL: expected ios or android");
    }
  }
  try {
    const service::PushAck pushed =
        push.push_sensorlogger(request.path_params[0], request.body, platform);
    if (pushed.test) return json_response(200, {{"test", true}, {"status", "ok"}});
    const service::IngestAck& ack = pushed.ack;
    return json_response(200,
                         {{"session_id", pushed.session_id},
                          {"created", pushed.created},
                          {"seq", ack.seq},
                          {"duplicate", ack.duplicate},
                          {"accepted_samples", ack.accepted_samples},
                          {"late_samples", ack.late_samples},
                          {"steps", ack.steps},
                          {"distance_m", ack.distance_m},
                          {"notes", pushed.notes}},
                         pushed.session_id);
  } catch (const service::PushRefused& error) {
    return refused(error.what());
  }
}

}  // namespace pedonav::api
