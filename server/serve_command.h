#pragma once

#include <string>
#include <vector>

#include "server/serve_config.h"

namespace pedonav::server {

// `pedonav serve`: opens the store, mounts the API and serves until SIGINT or SIGTERM, letting
// in-flight requests finish (their batches are committed) before it returns.
int run_serve(const std::vector<std::string>& args, const EnvLookup& env,
              const std::string& executable_path);

}  // namespace pedonav::server
