#pragma once

#include "api/event_streams.h"
#include "api/http_types.h"
#include "api/read_tickets.h"
#include "service/session_service.h"

namespace pedonav::api {

// What a session computed, read back: steps, the trajectory (JSON, GeoJSON, CSV), the track of
// attitude and position, the step-detection signal, and the live stream of steps (SSE) with the
// read tickets that open it from a browser.
Response get_steps(service::SessionService& sessions, const Request& request);
Response get_trajectory(service::SessionService& sessions, const Request& request);
Response get_track(service::SessionService& sessions, const Request& request);
Response get_signal(service::SessionService& sessions, const Request& request);
// Refused (429, 503) beyond the bounds of `streams`, before the stream starts.
Response get_events(service::SessionService& sessions, EventStreams& streams,
                    const Request& request);
// {"ticket", "expires_in_s"}: a read ticket for GET .../events?ticket= of this session.
Response post_events_ticket(service::SessionService& sessions, ReadTickets& tickets,
                            const Request& request);

}  // namespace pedonav::api
