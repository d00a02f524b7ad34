#pragma once

#include <iosfwd>
#include <string>

#include "server/serve_config.h"

namespace pedonav::server {

// `pedonav healthcheck`: one GET of the server's readiness endpoint, for a container's
// HEALTHCHECK (the slim image has no curl). Exit 0 when the answer is 2xx; 1 when the server does
// not answer within the timeout or answers anything else (503 while storage is unavailable);
// 2 for a URL it cannot use.
struct HealthcheckOptions {
  std::string url;        // empty: default_health_url(env)
  int timeout_s = 3;      // for connecting, and again for the answer
  bool insecure = false;  // https: do not verify the server's certificate
};

// The server this container runs, as `pedonav serve` would read its own environment:
// http://127.0.0.1:8080/readyz, with PEDONAV_PORT's port, PEDONAV_HOST's address unless it is a
// wildcard (0.0.0.0, ::), and https when PEDONAV_TLS_CERT is set. That https check skips
// certificate verification: it asks its own loopback listener about readiness, not identity.
std::string default_health_url(const EnvLookup& env);

int run_healthcheck(const HealthcheckOptions& options, const EnvLookup& env, std::ostream& out,
                    std::ostream& err);

}  // namespace pedonav::server
