#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <map>
#include <mutex>
#include <string>
#include <tuple>

namespace pedonav::api {

// Counters for /metrics in the Prometheus text format: requests by route, method and status, a
// request latency histogram, batches and samples accepted, sessions created.
class Metrics {
 public:
  void record_request(const std::string& method, const std::string& route, int status,
                      double seconds);
  void record_batch(std::uint64_t samples);
  void record_session_created() { ++sessions_created_; }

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
};

}  // namespace pedonav::api
