#include "live/live_service.hpp"

#include <thread>

namespace mien::live {

LiveService::LiveService(http::ApiContext& context, LiveLimits limits)
    : context_(context), limits_(std::move(limits)) {}

LiveService::~LiveService() {
  close_all();
  for (;;) {
    {
      std::lock_guard lock(mutex_);
      if (streams_.empty()) return;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

bool LiveService::matches(const std::string& path) {
  static const std::string prefix = "/api/v1/sessions/", suffix = "/live";
  if (path.size() <= prefix.size() + suffix.size() || path.rfind(prefix, 0) != 0) return false;
  if (path.compare(path.size() - suffix.size(), suffix.size(), suffix) != 0) return false;
  const std::string id = path.substr(prefix.size(), path.size() - prefix.size() - suffix.size());
  return !id.empty() && id.find('/') == std::string::npos;
}

void LiveService::close_all() {
  std::lock_guard lock(mutex_);
  closing_ = true;
  for (LiveStream* stream : streams_) close_from_server(*stream);
}

size_t LiveService::open_streams() const {
  std::lock_guard lock(mutex_);
  return streams_.size();
}

bool LiveService::enter(LiveStream* stream) {
  std::lock_guard lock(mutex_);
  if (closing_ || streams_.size() >= limits_.max_streams) return false;
  streams_.insert(stream);
  return true;
}

void LiveService::leave(LiveStream* stream) {
  std::lock_guard lock(mutex_);
  streams_.erase(stream);
}

}  // namespace mien::live
