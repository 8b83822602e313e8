// The threads that serve connections. httplib gives each open connection a thread for as long
// as it is open, including while it waits for a slow client's request line; with a fixed pool,
// a few hundred clients that connect and then send nothing would hold every thread until
// their read timeout, and nobody else would be answered. This pool keeps `ready` threads and
// starts more while every thread is busy, up to `most`; threads started beyond `ready` end
// after a while idle.
#pragma once

#include <chrono>
#include <condition_variable>
#include <deque>
#include <functional>
#include <list>
#include <mutex>
#include <thread>

#include <httplib.h>

namespace mien::http {

class ConnectionThreads final : public httplib::TaskQueue {
 public:
  // How long a thread beyond the ready ones waits for work before it ends.
  static constexpr auto kIdleLifetime = std::chrono::seconds(20);

  ConnectionThreads(size_t ready, size_t most);
  ~ConnectionThreads() override;

  void enqueue(std::function<void()> connection) override;
  void shutdown() override;  // serves what is queued, then joins every thread

  size_t threads() const;  // how many exist now
  size_t busy() const;     // how many are serving a connection

 private:
  void work(bool extra);
  void start_thread(bool extra);  // with mutex_ held
  void join_retired();            // with mutex_ held

  const size_t ready_, most_;
  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<std::function<void()>> queue_;
  std::list<std::thread> threads_, retired_;
  size_t idle_ = 0;
  bool stopping_ = false;
};

}  // namespace mien::http
