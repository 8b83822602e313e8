// The live channel: one WebSocket per session, on the API's own port, that speaks text as it
// arrives and streams the face back on one clock (docs/live.md). The HTTP server hands each
// connection whose first request line asks for /api/v1/sessions/{id}/live to serve(), which
// runs the stream on that connection's thread until it closes.
#pragma once

#include <atomic>
#include <chrono>
#include <cstddef>
#include <memory>
#include <mutex>
#include <set>
#include <string>

#include "http/api.hpp"

namespace mien::live {

struct LiveLimits {
  size_t max_streams = 32;                // open at once on this server (`serve --max-live`); more get 503
  std::chrono::seconds idle_timeout{60};  // a client that answers no ping for this long is closed
  std::string cors_origin;                // as the HTTP API's: also an origin browsers may connect from
};

class LiveStream;
void close_from_server(LiveStream& stream);  // from any thread: ends it with 1001 (live_stream.cpp)

class LiveService {
 public:
  LiveService(http::ApiContext& context, LiveLimits limits);
  ~LiveService();  // closes every stream and waits for them to end

  // Whether `path` is a live channel's (the connection is then handed to serve()).
  static bool matches(const std::string& path);
  void serve(int socket, std::string read);  // owns and closes the socket; `read`: bytes already read from it
  void close_all();  // ends every stream (1001 going away) and refuses new ones: the server stopping
  size_t open_streams() const;
  uint64_t dropped_frames() const { return dropped_frames_.load(); }  // for slow readers, since start
  void count_dropped_frame() { ++dropped_frames_; }

  // For the streams: registration, the context, the limits.
  bool enter(LiveStream* stream);  // false when full or closing
  void leave(LiveStream* stream);
  http::ApiContext& context() { return context_; }
  const LiveLimits& limits() const { return limits_; }

 private:
  http::ApiContext& context_;
  LiveLimits limits_;
  mutable std::mutex mutex_;
  std::set<LiveStream*> streams_;
  bool closing_ = false;
  std::atomic<uint64_t> dropped_frames_ = 0;
};

}  // namespace mien::live
