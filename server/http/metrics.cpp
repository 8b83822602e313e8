#include "http/metrics.hpp"

#include <sstream>
#include <tuple>

namespace mien::http {

void Metrics::record(const std::string& method, const std::string& route, int status, double seconds) {
  std::lock_guard lock(mutex_);
  ++requests_[{method, route.empty() ? "other" : route, status}];
  for (size_t i = 0; i < kBuckets.size(); ++i)
    if (seconds <= kBuckets[i]) ++bucket_counts_[i];
  ++count_;
  sum_ += seconds;
}

std::string Metrics::text(const std::map<std::string, double>& gauges) const {
  std::lock_guard lock(mutex_);
  std::ostringstream out;
  out << "# HELP mien_http_requests_total HTTP requests by method, route and status.\n"
      << "# TYPE mien_http_requests_total counter\n";
  for (const auto& [key, n] : requests_) {
    const auto& [method, route, status] = key;
    out << "mien_http_requests_total{method=\"" << method << "\",route=\"" << route << "\",status=\"" << status
        << "\"} " << n << "\n";
  }
  out << "# HELP mien_http_request_duration_seconds Time to answer a request.\n"
      << "# TYPE mien_http_request_duration_seconds histogram\n";
  for (size_t i = 0; i < kBuckets.size(); ++i)
    out << "mien_http_request_duration_seconds_bucket{le=\"" << kBuckets[i] << "\"} " << bucket_counts_[i] << "\n";
  out << "mien_http_request_duration_seconds_bucket{le=\"+Inf\"} " << count_ << "\n"
      << "mien_http_request_duration_seconds_sum " << sum_ << "\n"
      << "mien_http_request_duration_seconds_count " << count_ << "\n";
  for (const auto& [name, value] : gauges) out << "# TYPE " << name << " gauge\n" << name << " " << value << "\n";
  return out.str();
}

}  // namespace mien::http
