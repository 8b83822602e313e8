// Request counters and a latency histogram, written as Prometheus text.
#pragma once

#include <array>
#include <map>
#include <mutex>
#include <string>
#include <utility>

namespace mien::http {

class Metrics {
 public:
  void record(const std::string& method, const std::string& route, int status, double seconds);
  // The text exposition format (version 0.0.4), with the gauges appended.
  std::string text(const std::map<std::string, double>& gauges) const;

 private:
  // Upper bounds of the latency buckets, in seconds.
  static constexpr std::array<double, 10> kBuckets = {0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 1.0, 5.0};
  mutable std::mutex mutex_;
  std::map<std::tuple<std::string, std::string, int>, uint64_t> requests_;
  std::array<uint64_t, kBuckets.size()> bucket_counts_{};
  uint64_t count_ = 0;
  double sum_ = 0.0;
};

}  // namespace mien::http
