#pragma once

#include "api/http_types.h"
#include "service/session_service.h"

namespace pedonav::api {

// A device's profile: its sensor calibration, set or estimated from still recordings, and its
// step length, which the device's next sessions start from.
Response get_device(service::SessionService& sessions, const Request& request);
Response put_device_calibration(service::SessionService& sessions, const Request& request);
Response estimate_device_calibration(service::SessionService& sessions, const Request& request);

}  // namespace pedonav::api
