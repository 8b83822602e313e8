// Bounds concurrent renders: `workers` run at once, `capacity` more may wait; beyond that a
// request is turned away (the API answers 503 with Retry-After) instead of piling up.
#pragma once

#include <condition_variable>
#include <functional>
#include <mutex>

namespace mien::http {

class RenderQueue {
 public:
  RenderQueue(int workers, int capacity) : workers_(workers), capacity_(capacity) {}

  // Runs `work` when a worker is free; false (without running it) when the queue is full.
  bool run(const std::function<void()>& work) {
    {
      std::unique_lock lock(mutex_);
      if (active_ >= workers_ && waiting_ >= capacity_) return false;
      ++waiting_;
      free_.wait(lock, [&] { return active_ < workers_; });
      --waiting_;
      ++active_;
    }
    struct Release {
      RenderQueue& q;
      ~Release() {
        std::lock_guard lock(q.mutex_);
        --q.active_;
        q.free_.notify_one();
      }
    } release{*this};
    work();
    return true;
  }

  int depth() const {
    std::lock_guard lock(mutex_);
    return waiting_ + active_;
  }

 private:
  const int workers_, capacity_;
  mutable std::mutex mutex_;
  std::condition_variable free_;
  int active_ = 0, waiting_ = 0;
};

}  // namespace mien::http
