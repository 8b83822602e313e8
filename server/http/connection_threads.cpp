#include "http/connection_threads.hpp"

namespace mien::http {

ConnectionThreads::ConnectionThreads(size_t ready, size_t most) : ready_(ready), most_(std::max(ready, most)) {
  std::lock_guard lock(mutex_);
  for (size_t i = 0; i < ready_; ++i) start_thread(false);
}

ConnectionThreads::~ConnectionThreads() {
  shutdown();
}

void ConnectionThreads::start_thread(bool extra) {
  threads_.emplace_back();
  threads_.back() = std::thread([this, extra] { work(extra); });
}

void ConnectionThreads::join_retired() {
  for (std::thread& t : retired_)
    if (t.joinable()) t.join();
  retired_.clear();
}

void ConnectionThreads::enqueue(std::function<void()> connection) {
  {
    std::lock_guard lock(mutex_);
    queue_.push_back(std::move(connection));
    if (!stopping_ && idle_ < queue_.size() && threads_.size() < most_) start_thread(true);
  }
  wake_.notify_one();
}

void ConnectionThreads::work(bool extra) {
  std::unique_lock lock(mutex_);
  for (;;) {
    ++idle_;
    const bool woke = wake_.wait_for(lock, kIdleLifetime, [&] { return stopping_ || !queue_.empty(); });
    --idle_;
    if (queue_.empty() && (stopping_ || (!woke && extra))) break;
    if (queue_.empty()) continue;
    std::function<void()> connection = std::move(queue_.front());
    queue_.pop_front();
    lock.unlock();
    connection();
    lock.lock();
    join_retired();
  }
  if (stopping_) return;  // shutdown() joins every thread
  // An extra thread that idled out: hand its own handle over to be joined by another.
  for (auto it = threads_.begin(); it != threads_.end(); ++it)
    if (it->get_id() == std::this_thread::get_id()) {
      retired_.splice(retired_.end(), threads_, it);
      break;
    }
}

void ConnectionThreads::shutdown() {
  std::list<std::thread> all;
  {
    std::lock_guard lock(mutex_);
    if (stopping_ && threads_.empty() && retired_.empty()) return;
    stopping_ = true;
  }
  wake_.notify_all();
  for (;;) {
    {
      std::lock_guard lock(mutex_);
      all.splice(all.end(), threads_);
      all.splice(all.end(), retired_);
    }
    if (all.empty()) break;
    for (std::thread& t : all)
      if (t.joinable()) t.join();
    all.clear();
  }
}

size_t ConnectionThreads::threads() const {
  std::lock_guard lock(mutex_);
  return threads_.size();
}

size_t ConnectionThreads::busy() const {
  std::lock_guard lock(mutex_);
  return threads_.size() - idle_;
}

}  // namespace mien::http
