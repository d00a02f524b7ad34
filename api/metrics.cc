#include "api/metrics.h"

#include <sstream>

namespace pedonav::api {
namespace {

// Label values may hold regex characters and quotes; the exposition format escapes \ " and \n.
std::string escape(const std::string& value) {
  std::string out;
  for (const char c : value) {
    if (c == '\\' || c == '"') out += '\\';
    if (c == '\n') {
      out += "\\n";
      continue;
    }
    out += c;
  }
  return out;
}

}  // namespace

void Metrics::record_request(const std::string& method, const std::string& route, int status,
                             double seconds) {
  const std::lock_guard lock(mutex_);
  ++requests_[{method, route.empty() ? "unmatched" : route, status}];
  for (std::size_t i = 0; i < kBucketsS.size(); ++i) {
    if (seconds <= kBucketsS[i]) ++bucket_counts_[i];
  }
  ++latency_count_;
  latency_sum_s_ += seconds;
}

void Metrics::record_batch(std::uint64_t samples) {
  ++batches_;
  samples_ += samples;
}

std::string Metrics::render() const {
  std::ostringstream out;
  out << "# HELP pedonav_http_requests_total HTTP requests by route, method and status.\n"
      << "# TYPE pedonav_http_requests_total counter\n";
  const std::lock_guard lock(mutex_);
  for (const auto& [key, count] : requests_) {
    const auto& [method, route, status] = key;
    out << "pedonav_http_requests_total{method=\"" << escape(method) << "\",route=\""
        << escape(route) << "\",status=\"" << status << "\"} " << count << "\n";
  }
  out << "# HELP pedonav_http_request_duration_seconds Time from request read to response.\n"
      << "# TYPE pedonav_http_request_duration_seconds histogram\n";
  for (std::size_t i = 0; i < kBucketsS.size(); ++i) {
    out << "pedonav_http_request_duration_seconds_bucket{le=\"" << kBucketsS[i] << "\"} "
        << bucket_counts_[i] << "\n";
  }
  out << "pedonav_http_request_duration_seconds_bucket{le=\"+Inf\"} " << latency_count_ << "\n"
      << "pedonav_http_request_duration_seconds_sum " << latency_sum_s_ << "\n"
      << "pedonav_http_request_duration_seconds_count " << latency_count_ << "\n";
  out << "# HELP pedonav_batches_total Sample batches accepted.\n"
      << "# TYPE pedonav_batches_total counter\n"
      << "pedonav_batches_total " << batches_.load() << "\n"
      << "# HELP pedonav_samples_total Sensor samples accepted.\n"
      << "# TYPE pedonav_samples_total counter\n"
      << "pedonav_samples_total " << samples_.load() << "\n"
      << "# HELP pedonav_sessions_created_total Sessions created.\n"
      << "# TYPE pedonav_sessions_created_total counter\n"
      << "pedonav_sessions_created_total " << sessions_created_.load() << "\n";
  if (connection_gauges_) {
    const ConnectionGauges gauges = connection_gauges_();
    out << "# HELP pedonav_connections_open Client connections open, idle ones included.\n"
        << "# TYPE pedonav_connections_open gauge\n"
        << "pedonav_connections_open " << gauges.open << "\n"
        << "# HELP pedonav_workers Worker threads started (they exit after a minute idle).\n"
        << "# TYPE pedonav_workers gauge\n"
        << "pedonav_workers " << gauges.workers << "\n"
        << "# HELP pedonav_requests_in_progress Requests being served or waiting for a worker.\n"
        << "# TYPE pedonav_requests_in_progress gauge\n"
        << "pedonav_requests_in_progress " << gauges.busy << "\n"
        << "# HELP pedonav_connections_refused_total Answered 503: every worker busy, or too many "
           "connections.\n"
        << "# TYPE pedonav_connections_refused_total counter\n"
        << "pedonav_connections_refused_total " << gauges.refused << "\n"
        << "# HELP pedonav_header_timeouts_total Answered 408: headers slower than "
           "--header-timeout.\n"
        << "# TYPE pedonav_header_timeouts_total counter\n"
        << "pedonav_header_timeouts_total " << gauges.timed_out << "\n";
  }
  return out.str();
}

void Metrics::set_connection_gauges(std::function<ConnectionGauges()> read) {
  const std::lock_guard lock(mutex_);
  connection_gauges_ = std::move(read);
}

}  // namespace pedonav::api
