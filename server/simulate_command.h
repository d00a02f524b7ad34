#pragma once

#include <cstdint>
#include <iosfwd>
#include <string>

namespace pedonav::server {

// `pedonav simulate`: writes a synthetic recording with its truth.
struct SimulateOptions {
  std::string scenario = "corridor";
  std::string out_dir;
  std::uint64_t seed = 1;
};

int run_simulate(const SimulateOptions& options, std::ostream& out, std::ostream& err);

}  // namespace pedonav::server
