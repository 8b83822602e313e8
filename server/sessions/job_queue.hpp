// Background jobs: exports (an animation rendered to a video, a GIF or PNG frames) and speech
// from a recording. A job is a row in the database (storage/store.hpp) with what running it
// needs (its spec as JSON, and any input bytes), so any replica can run it: each replica's
// workers take waiting jobs with a lease they renew while they work (PostgreSQL: FOR UPDATE
// SKIP LOCKED), and a job whose replica dies is taken up by another once its lease runs out.
// Results are stored with the job; the oldest finished jobs are dropped past kKeptJobs.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "mien/base/error.hpp"
#include "storage/store.hpp"

namespace mien::sessions {

inline constexpr size_t kKeptJobs = 64;
// A job is given up after its replica stopped (died, or lost the database) this many times.
inline constexpr int kMaxJobAttempts = 3;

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
  virtual bool stopping() const = 0;     // the server is stopping, or another replica took the job
  // Issues of a failure (with the pointer each names), kept in the job's status.
  virtual void fail_with(std::vector<std::pair<std::string, std::string>> issues) = 0;
};

// A job as its runner gets it: what was stored when it was submitted.
struct JobRequest {
  std::string id, session_id;
  std::string spec;   // JSON
  std::string input;  // bytes (a recording), or empty
};
using JobRunner = std::function<Result<JobOutput>(const JobRequest&, JobControl&)>;

struct JobQueueOptions {
  std::string replica;                     // this server's name in the jobs' owner column
  std::chrono::milliseconds lease{30000};  // renewed every lease/3 (at most every 0.5 s) while running
  std::chrono::milliseconds poll{500};     // how often idle workers look for other replicas' jobs
};

class JobQueue {
 public:
  JobQueue(std::shared_ptr<storage::Store> store, JobQueueOptions options);
  // Stops the workers; a running job goes back to the queue for another replica (or this one's
  // next start) to run.
  ~JobQueue();

  // The runner of each kind of job, given before start().
  void handle(const std::string& kind, JobRunner runner);
  void start();

  Result<std::string> submit(const std::string& kind, JobLane lane, const std::string& session_id,
                             const std::string& token_sha256, long total_steps, const std::string& spec,
                             const std::string& input = "");
  std::optional<JobStatus> status(const std::string& id) const;
  // The finished result; nullopt unless the job is done.
  std::optional<std::shared_ptr<const std::string>> result(const std::string& id) const;
  size_t pending(JobLane lane) const;  // queued or running, on any replica

 private:
  class Control;
  void work(JobLane lane);
  void run(storage::JobRow job);
  void renew_leases();

  std::shared_ptr<storage::Store> store_;
  JobQueueOptions options_;
  std::map<std::string, JobRunner> runners_;
  mutable std::mutex mutex_;
  std::condition_variable wake_;
  // This replica's, for renewing their leases: shared, because the renewal uses a job's control
  // outside the lock, while the job may end and let go of it.
  std::map<std::string, std::shared_ptr<Control>> running_;
  bool stopping_ = false;
  uint64_t submissions_ = 0;  // jobs submitted here: wakes this replica's workers at once
  std::atomic<bool> stopping_flag_ = false;
  std::vector<std::thread> workers_;
};

}  // namespace mien::sessions
