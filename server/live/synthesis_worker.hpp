// The clauses of one live stream, synthesised by espeak-ng one after another on a thread of
// their own, off the stream's; each result goes to `done` (which the stream posts back to its
// io_context). A job carries the stream's interrupt count when it was queued, so that results
// of clauses interrupted since can be dropped. The clause's prosody (its pitch measured) is found
// here too, for the speaker's face.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <mutex>
#include <thread>

#include "mien/speech/prosody.hpp"
#include "mien/speech/speech.hpp"

namespace mien::live {

struct SynthesisJob {
  uint64_t generation = 0;
  SpeechInput input;
  std::vector<ProsodyEvent> prosody;  // the synthesis's, found on the worker too
  std::string said;                   // the clause as sent (input.text may carry a mark before it)
  // Where `said` begins in input.text.
  size_t input_offset() const { return input.text.size() - said.size(); }
};

class SynthesisWorker {
 public:
  using Done = std::function<void(SynthesisJob, Result<Synthesis>)>;
  explicit SynthesisWorker(Done done) : done_(std::move(done)), thread_([this] { run(); }) {}
  ~SynthesisWorker() {
    {
      std::lock_guard lock(mutex_);
      stopping_ = true;
    }
    wake_.notify_all();
    thread_.join();
  }
  size_t queued() const {
    std::lock_guard lock(mutex_);
    return queue_.size();
  }
  void push(SynthesisJob job) {
    {
      std::lock_guard lock(mutex_);
      queue_.push_back(std::move(job));
    }
    wake_.notify_one();
  }
  void clear() {
    std::lock_guard lock(mutex_);
    queue_.clear();
  }
  bool busy() const {
    std::lock_guard lock(mutex_);
    return working_ || !queue_.empty();
  }

 private:
  void run() {
    for (;;) {
      SynthesisJob job;
      {
        std::unique_lock lock(mutex_);
        wake_.wait(lock, [&] { return stopping_ || !queue_.empty(); });
        if (stopping_) return;
        job = std::move(queue_.front());
        queue_.pop_front();
        working_ = true;
      }
      Result<Synthesis> made = SpeechEngine::instance().synthesize(job.input);
      if (made.ok()) job.prosody = synthesis_prosody(job.input, *made);
      done_(std::move(job), std::move(made));
      std::lock_guard lock(mutex_);
      working_ = false;
    }
  }

  Done done_;
  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<SynthesisJob> queue_;
  bool working_ = false, stopping_ = false;
  std::thread thread_;  // last: it starts once the rest exists
};

}  // namespace mien::live
