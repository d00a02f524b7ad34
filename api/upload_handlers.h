#pragma once

#include "api/http_types.h"
#include "api/metrics.h"
#include "service/session_service.h"

namespace pedonav::api {

// Data into a session: a batch of samples as JSON (idempotent by seq), or a whole recording
// uploaded as CSV parts or as one file in another format (ilc, ipin, Sensor Logger, phyphox).
Response post_batch(service::SessionService& sessions, Metrics& metrics, const Request& request);
Response post_recording(service::SessionService& sessions, const Request& request);

}  // namespace pedonav::api
