#pragma once

#include <functional>
#include <memory>
#include <string>

#include "api/api_keys.h"
#include "api/event_streams.h"
#include "api/metrics.h"
#include "api/read_tickets.h"
#include "api/router.h"
#include "service/push_service.h"
#include "service/session_service.h"

namespace pedonav::api {

struct RouteContext {
  service::SessionService& sessions;
  service::PushService& push;  // push tokens and the apps' push endpoints
  Metrics& metrics;
  const ApiKeys& keys;          // empty: no authentication, every session has owner ""
  std::function<bool()> ready;  // the store answers
};

// Mounts the v1 API, health, metrics and the OpenAPI document (api/openapi.json) on `router`.
// `tickets` holds the event stream's read tickets (tests pass one with their own clock);
// `stream_settings` bounds the open event streams.
void mount_routes(Router& router, const RouteContext& context,
                  std::shared_ptr<ReadTickets> tickets = std::make_shared<ReadTickets>(),
                  EventStreamSettings stream_settings = {});

// The OpenAPI 3.1 document served at /v1/openapi.json.
const std::string& openapi_document();

}  // namespace pedonav::api
