#include "sessions/job_queue.hpp"

#include "sessions/session_service.hpp"

namespace mien::sessions {

struct JobQueue::Job {
  JobStatus status;
  JobLane lane = JobLane::render;
  JobTask task;
  std::shared_ptr<const std::string> result;
};

class JobQueue::Control : public JobControl {
 public:
  Control(JobQueue& queue, Job& job) : queue_(queue), job_(job) {}
  void progress(long done) override {
    std::lock_guard lock(queue_.mutex_);
    job_.status.done = std::min(done, job_.status.total);
  }
  bool stopping() const override {
    std::lock_guard lock(queue_.mutex_);
    return queue_.stopping_;
  }
  void fail_with(std::vector<std::pair<std::string, std::string>> issues) override {
    std::lock_guard lock(queue_.mutex_);
    job_.status.issues = std::move(issues);
  }

 private:
  JobQueue& queue_;
  Job& job_;
};

JobQueue::JobQueue() {
  for (size_t lane = 0; lane < kJobLanes; ++lane) workers_.emplace_back([this, lane] { work(JobLane(lane)); });
}

JobQueue::~JobQueue() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
    wake_.notify_all();
  }
  for (std::thread& worker : workers_) worker.join();
}

std::string JobQueue::submit(const std::string& kind, JobLane lane, const std::string& session_id,
                             const std::string& token_sha256, long total_steps, JobTask task) {
  auto job = std::make_shared<Job>();
  job->status.id = random_hex(16);
  job->status.kind = kind;
  job->status.session_id = session_id;
  job->status.token_sha256 = token_sha256;
  job->status.total = total_steps;
  job->lane = lane;
  job->task = std::move(task);
  std::lock_guard lock(mutex_);
  jobs_[job->status.id] = job;
  order_.push_back(job->status.id);
  queues_[size_t(lane)].push_back(job);
  trim();
  wake_.notify_all();
  return job->status.id;
}

void JobQueue::trim() {
  while (order_.size() > kKeptJobs) {
    const auto oldest = jobs_.find(order_.front());
    if (oldest != jobs_.end() &&
        (oldest->second->status.state == "queued" || oldest->second->status.state == "running"))
      break;  // never drop unfinished work
    if (oldest != jobs_.end()) jobs_.erase(oldest);
    order_.pop_front();
  }
}

std::optional<JobStatus> JobQueue::status(const std::string& id) const {
  std::lock_guard lock(mutex_);
  const auto found = jobs_.find(id);
  if (found == jobs_.end()) return std::nullopt;
  return found->second->status;
}

std::optional<std::shared_ptr<const std::string>> JobQueue::result(const std::string& id) const {
  std::lock_guard lock(mutex_);
  const auto found = jobs_.find(id);
  if (found == jobs_.end() || found->second->status.state != "done") return std::nullopt;
  return found->second->result;
}

size_t JobQueue::queued() const {
  std::lock_guard lock(mutex_);
  size_t n = 0;
  for (const auto& q : queues_) n += q.size();
  return n;
}

size_t JobQueue::pending(JobLane lane) const {
  std::lock_guard lock(mutex_);
  size_t n = 0;
  for (const auto& [id, job] : jobs_)
    n += job->lane == lane && (job->status.state == "queued" || job->status.state == "running");
  return n;
}

void JobQueue::work(JobLane lane) {
  auto& queue = queues_[size_t(lane)];
  for (;;) {
    std::shared_ptr<Job> job;
    {
      std::unique_lock lock(mutex_);
      wake_.wait(lock, [&] { return stopping_ || !queue.empty(); });
      if (stopping_) return;
      job = queue.front();
      queue.pop_front();
      job->status.state = "running";
    }
    run(*job);
  }
}

void JobQueue::run(Job& job) {
  Control control(*this, job);
  Result<JobOutput> output = Error{"the job did not run"};
  try {
    output = job.task(control);
  } catch (const std::exception& e) {  // a job must not take its worker down with it
    output = Error{std::string("unexpected error: ") + e.what()};
  }
  std::lock_guard lock(mutex_);
  job.task = nullptr;  // what it captured (an export's animation, a recording) is no longer needed
  if (!output.ok()) {
    job.status.state = "failed";
    job.status.error = output.error().message;
    return;
  }
  job.result = std::make_shared<const std::string>(std::move(output->bytes));
  job.status.result_bytes = job.result->size();
  job.status.content_type = std::move(output->content_type);
  job.status.filename = std::move(output->filename);
  job.status.done = job.status.total;
  job.status.state = "done";
}

}  // namespace mien::sessions
