#include "api/session_handlers.h"

#include "api/handler_support.h"
#include "api/session_json.h"

namespace pedonav::api {

Response create_session(service::SessionService& sessions, Metrics& metrics,
                        const Request& request) {
  const auto [created, session] =
      sessions.create_session(request.owner, parse_optional_body(request), std::nullopt);
  metrics.record_session_created();
  Response response = json_response(created ? 201 : 200, session_to_json(session), session.id);
  response.headers.emplace_back("Location", "/v1/sessions/" + session.id);
  return response;
}

Response put_session(service::SessionService& sessions, Metrics& metrics, const Request& request) {
  const auto [created, session] =
      sessions.create_session(request.owner, parse_optional_body(request), request.path_params[0]);
  if (created) metrics.record_session_created();
  return json_response(created ? 201 : 200, session_to_json(session), request.path_params[0]);
}

Response list_sessions(service::SessionService& sessions, const Request& request) {
  const std::size_t limit = query_uint(request, "limit", 50, 500);
  return json_response(
      200, session_page_to_json(sessions.list_sessions(request.owner, limit == 0 ? 50 : limit,
                                                       request.query_param("cursor"))));
}

Response get_session(service::SessionService& sessions, const Request& request) {
  return json_response(200,
                       session_to_json(sessions.get_session(request.owner, request.path_params[0])),
                       request.path_params[0]);
}

Response patch_session(service::SessionService& sessions, const Request& request) {
  return json_response(200,
                       session_to_json(sessions.reprocess(request.owner, request.path_params[0],
                                                          parse_body(request))),
                       request.path_params[0]);
}

Response delete_session(service::SessionService& sessions, const Request& request) {
  sessions.delete_session(request.owner, request.path_params[0]);
  Response response;
  response.status = 204;
  response.content_type.clear();
  response.session_id = request.path_params[0];
  return response;
}

Response end_session(service::SessionService& sessions, const Request& request) {
  return json_response(200,
                       session_to_json(sessions.end_session(request.owner, request.path_params[0])),
                       request.path_params[0]);
}

Response get_summary(service::SessionService& sessions, const Request& request) {
  return json_response(
      200, summary_table_to_json(sessions.get_session(request.owner, request.path_params[0])),
      request.path_params[0]);
}

Response post_step_length(service::SessionService& sessions, const Request& request) {
  return json_response(200,
                       step_length_to_json(sessions.calibrate_step_length(
                           request.owner, request.path_params[0], parse_body(request))),
                       request.path_params[0]);
}

}  // namespace pedonav::api
