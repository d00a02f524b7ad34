#include "api/device_handlers.h"

#include "api/device_json.h"
#include "api/handler_support.h"
#include "api/problem.h"

namespace pedonav::api {

Response get_device(service::SessionService& sessions, const Request& request) {
  return json_response(200,
                       device_to_json(sessions.get_device(request.owner, request.path_params[0])));
}

Response put_device_calibration(service::SessionService& sessions, const Request& request) {
  return json_response(200, device_to_json(sessions.put_device_calibration(
                                request.owner, request.path_params[0], parse_body(request))));
}

Response estimate_device_calibration(service::SessionService& sessions, const Request& request) {
  require_json(request);
  // Stored only when asked, as POST .../step-length: an estimate is looked at before it is kept.
  const std::string store_text = request.query_param("store").value_or("false");
  if (store_text != "true" && store_text != "false") {
    throw bad_request("query parameter store: expected true or false");
  }
  const bool store = store_text == "true";
  return json_response(200, estimate_to_json(sessions.estimate_device_calibration(
                                request.owner, request.path_params[0], request.body, store)));
}

}  // namespace pedonav::api
