// What a live stream records into its session (docs/live.md, "Recording into the session"):
// database writes, done in order on a thread of their own so that the stream's frames never wait
// for them. Each job posts its own answer back to the stream. Jobs queued when the stream ends
// are still done: what was said is kept.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "http/api.hpp"
#include "mien/base/error.hpp"
#include "mien/speech/speech.hpp"

namespace mien::live {

// Puts `clip`, spoken from stream time `start`, into the session: with its sound when `samples`
// (16 kHz) are given, stored with the session. `origin` is the session time of stream time 0,
// set by the first recording. The clip's id, or "" with `issues` saying why not.
std::string record_clip(http::ApiContext& context, const std::string& session, SpeechClip clip,
                        std::vector<int16_t> samples, double start, std::optional<double>& origin, InputIssues& issues);

class Recorder {
 public:
  Recorder() : thread_([this] { run(); }) {}
  ~Recorder() {
    {
      std::lock_guard lock(mutex_);
      stopping_ = true;
    }
    wake_.notify_all();
    thread_.join();
  }
  Recorder(const Recorder&) = delete;
  Recorder& operator=(const Recorder&) = delete;

  void push(std::function<void()> job) {
    {
      std::lock_guard lock(mutex_);
      queue_.push_back(std::move(job));
    }
    wake_.notify_one();
  }

 private:
  void run() {
    for (;;) {
      std::function<void()> job;
      {
        std::unique_lock lock(mutex_);
        wake_.wait(lock, [&] { return stopping_ || !queue_.empty(); });
        if (queue_.empty()) return;  // stopping, and all is done
        job = std::move(queue_.front());
        queue_.pop_front();
      }
      job();
    }
  }

  std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<std::function<void()>> queue_;
  bool stopping_ = false;
  std::thread thread_;  // last: it starts once the rest exists
};

}  // namespace mien::live
