#pragma once

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <mutex>
#include <string>
#include <tuple>

namespace pedonav::api {

// The connection layer's state as the server reports it (server/connection_manager.h): what it
// answers itself (503 when full, 408 for slow headers) never reaches the router's counters.
struct ConnectionGauges {
  std::size_t open = 0;
  std::size_t workers = 0;
  std::size_t busy = 0;
  std::uint64_t refused = 0;
  std::uint64_t timed_out = 0;
};

// Counters for /metrics in the Prometheus text format: requests by route, method and status, a
// request latency histogram, batches and samples accepted, sessions created.
class Metrics {
 public:
  void record_request(const std::string& method, const std::string& route, int status,
                      double seconds);
  void record_batch(std::uint64_t samples);
  void record_session_created() { ++sessions_created_; }
  // Called on every render; empty (the default, and under TLS) leaves the connection lines out.
  void set_connection_gauges(std::function<ConnectionGauges()> read);

  std::string render() const;

 private:
  static constexpr std::array<double, 12> kBucketsS = {0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025,
                                                       0.05,   0.1,   0.25,   0.5,   1.0,  5.0};
  mutable std::mutex mutex_;
  std::map<std::tuple<std::string, std::string, int>, std::uint64_t> requests_;
  std::array<std::uint64_t, kBucketsS.size()> bucket_counts_{};
  std::uint64_t latency_count_ = 0;
  double latency_sum_s_ = 0.0;
  std::atomic<std::uint64_t> batches_ = 0;
  std::atomic<std::uint64_t> samples_ = 0;
  std::atomic<std::uint64_t> sessions_created_ = 0;
  std::function<ConnectionGauges()> connection_gauges_;  // guarded by mutex_
};

}  // namespace pedonav::api
