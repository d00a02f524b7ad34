#pragma once

#include "api/http_types.h"
#include "service/push_service.h"

namespace pedonav::api {

// Push tokens (an API key's owner creates, lists and revokes them) and the push endpoints phone
// apps post to with a token in the URL (service/push_service.h).
Response create_push_token(service::PushService& push, const Request& request);
Response list_push_tokens(service::PushService& push, const Request& request);
Response revoke_push_token(service::PushService& push, const Request& request);

// POST /v1/push/sensorlogger/{token}[?platform=ios|android]: 200 with the session's figures, or
// 499 with a text body for what the user must see (Sensor Logger shows it once per recording).
Response push_sensorlogger(service::PushService& push, const Request& request);

}  // namespace pedonav::api
