// Background jobs: exports (an animation rendered to a video, a GIF or PNG frames) and speech
// from a recording, each run on a worker thread with progress to poll and a result to fetch.
// Results stay in memory; the oldest finished jobs are dropped past kKeptJobs.
#pragma once

#include <condition_variable>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "mien/error.hpp"

namespace mien::sessions {

inline constexpr size_t kKeptJobs = 32;

// Each lane has its own worker, so a recording's recognition does not wait behind a long export.
enum class JobLane { render, speech };
inline constexpr size_t kJobLanes = 2;

struct JobStatus {
  std::string id;
  std::string kind;  // "export" or "speech"
  std::string session_id;
  std::string token_sha256;      // the creating session's: the same bearer token reads the job
  std::string state = "queued";  // queued, running, done, failed
  long done = 0, total = 0;      // steps: an export's frames, a recognition's thousandths
  std::string error;
  std::vector<std::pair<std::string, std::string>> issues;  // a failed job's, as JSON pointer and message
  std::string content_type, filename;
  size_t result_bytes = 0;
};

// What a finished job gives back.
struct JobOutput {
  std::string bytes;
  std::string content_type, filename;
};

// What a job's task can see of its job: report progress, and stop when the server does.
class JobControl {
 public:
  virtual ~JobControl() = default;
  virtual void progress(long done) = 0;  // of the total given at submission
  virtual bool stopping() const = 0;
  // Issues of a failure (with the pointer each names), kept in the job's status.
  virtual void fail_with(std::vector<std::pair<std::string, std::string>> issues) = 0;
};

using JobTask = std::function<Result<JobOutput>(JobControl&)>;

class JobQueue {
 public:
  JobQueue();
  ~JobQueue();  // finishes the running jobs, drops the queued ones

  std::string submit(const std::string& kind, JobLane lane, const std::string& session_id,
                     const std::string& token_sha256, long total_steps, JobTask task);
  std::optional<JobStatus> status(const std::string& id) const;
  // The finished result; nullopt unless the job is done.
  std::optional<std::shared_ptr<const std::string>> result(const std::string& id) const;
  size_t queued() const;
  size_t pending(JobLane lane) const;  // queued or running

 private:
  struct Job;
  class Control;
  void work(JobLane lane);
  void run(Job& job);
  void trim();  // with mutex_ held

  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::map<std::string, std::shared_ptr<Job>> jobs_;
  std::deque<std::string> order_;  // submission order, for trimming
  std::deque<std::shared_ptr<Job>> queues_[kJobLanes];
  bool stopping_ = false;
  std::vector<std::thread> workers_;
};

}  // namespace mien::sessions
