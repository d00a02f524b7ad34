#pragma once

#include "api/http_types.h"
#include "api/metrics.h"
#include "service/session_service.h"

namespace pedonav::api {

// A session's lifecycle: create (POST, or PUT with the client's id), read, list, reprocess with
// other settings (PATCH), end, delete, its summary and its step-length calibration.
Response create_session(service::SessionService& sessions, Metrics& metrics,
                        const Request& request);
Response put_session(service::SessionService& sessions, Metrics& metrics, const Request& request);
Response list_sessions(service::SessionService& sessions, const Request& request);
Response get_session(service::SessionService& sessions, const Request& request);
Response patch_session(service::SessionService& sessions, const Request& request);
Response delete_session(service::SessionService& sessions, const Request& request);
Response end_session(service::SessionService& sessions, const Request& request);
Response get_summary(service::SessionService& sessions, const Request& request);
Response post_step_length(service::SessionService& sessions, const Request& request);

}  // namespace pedonav::api
