#include "sessions/job_queue.hpp"
#include "security/secrets.hpp"

#include <nlohmann/json.hpp>

#include "sessions/session_service.hpp"

namespace mien::sessions {

class JobQueue::Control : public JobControl {
 public:
  Control(JobQueue& queue, std::string id) : queue_(queue), id_(std::move(id)) {}
  void progress(long done) override { done_ = done; }
  bool stopping() const override { return queue_.stopping_flag_ || lost_; }
  void fail_with(std::vector<std::pair<std::string, std::string>> issues) override {
    std::lock_guard lock(mutex_);
    issues_ = std::move(issues);
  }
  std::string issues_json() const {
    std::lock_guard lock(mutex_);
    if (issues_.empty()) return "";
    nlohmann::json out = nlohmann::json::array();
    for (const auto& [pointer, message] : issues_) out.push_back({{"pointer", pointer}, {"message", message}});
    return out.dump();
  }
  const std::string& id() const { return id_; }
  long done() const { return done_; }
  void lose() { lost_ = true; }
  bool lost() const { return lost_; }

 private:
  JobQueue& queue_;
  std::string id_;
  std::atomic<long> done_ = 0;
  std::atomic<bool> lost_ = false;
  mutable std::mutex mutex_;
  std::vector<std::pair<std::string, std::string>> issues_;
};

JobQueue::JobQueue(std::shared_ptr<storage::Store> store, JobQueueOptions options)
    : store_(std::move(store)), options_(std::move(options)) {
  if (options_.replica.empty()) options_.replica = secrets::random_hex(8);
}

void JobQueue::handle(const std::string& kind, JobRunner runner) {
  runners_[kind] = std::move(runner);
}

void JobQueue::start() {
  for (size_t lane = 0; lane < kJobLanes; ++lane) workers_.emplace_back([this, lane] { work(JobLane(lane)); });
  workers_.emplace_back([this] { renew_leases(); });
}

JobQueue::~JobQueue() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
    stopping_flag_ = true;
    wake_.notify_all();
  }
  for (std::thread& worker : workers_) worker.join();
}

Result<std::string> JobQueue::submit(const std::string& kind, JobLane lane, const std::string& session_id,
                                     const std::string& token_sha256, long total_steps, const std::string& spec,
                                     const std::string& input) {
  storage::JobRow row;
  row.id = secrets::random_hex(16);
  row.kind = kind;
  row.lane = int(lane);
  row.session = session_id;
  row.token_sha256 = token_sha256;
  row.total = total_steps;
  row.spec = spec;
  row.input = input;
  if (Status s = store_->insert_job(row); !s.ok()) return s.error();
  {
    std::lock_guard lock(mutex_);
    ++submissions_;
  }
  wake_.notify_all();
  return row.id;
}

std::optional<JobStatus> JobQueue::status(const std::string& id) const {
  // A job running here reports its progress now, not at its last lease renewal. Its progress is
  // read before its row: a job that ends in between is then either done in the row, or running
  // there with this progress, never with its older, stored one (progress went back otherwise).
  std::optional<long> live;
  {
    std::lock_guard lock(mutex_);
    if (const auto here = running_.find(id); here != running_.end()) live = here->second->done();
  }
  auto row = store_->job(id);
  if (!row.ok() || !*row) return std::nullopt;
  const storage::JobRow& j = **row;
  JobStatus s{.id = j.id,
              .kind = j.kind,
              .session_id = j.session,
              .token_sha256 = j.token_sha256,
              .state = j.state,
              .done = long(j.done),
              .total = long(j.total),
              .error = j.error,
              .content_type = j.content_type,
              .filename = j.filename,
              .result_bytes = size_t(j.result_bytes)};
  if (live && s.state == "running") s.done = std::min(std::max(*live, s.done), s.total);
  const auto issues = nlohmann::json::parse(j.issues, nullptr, false);
  if (issues.is_array())
    for (const auto& i : issues) s.issues.emplace_back(i.value("pointer", ""), i.value("message", ""));
  return s;
}

std::optional<std::shared_ptr<const std::string>> JobQueue::result(const std::string& id) const {
  auto bytes = store_->job_result(id);
  if (!bytes.ok() || !*bytes) return std::nullopt;
  return std::make_shared<const std::string>(std::move(bytes.value()).value());
}

size_t JobQueue::pending(JobLane lane) const {
  auto n = store_->pending_jobs(int(lane));
  return n.ok() ? size_t(*n) : 0;
}

void JobQueue::work(JobLane lane) {
  for (;;) {
    uint64_t submitted = 0;
    {
      std::unique_lock lock(mutex_);
      if (stopping_) return;
      submitted = submissions_;
    }
    auto claimed = store_->claim_job(int(lane), options_.replica, options_.lease.count(), kMaxJobAttempts);
    if (claimed.ok() && *claimed) {
      run(std::move(claimed.value()).value());
      continue;
    }
    // Nothing waiting (or the database is away): wait for a job submitted here, or look again
    // for one another replica queued or left behind.
    std::unique_lock lock(mutex_);
    wake_.wait_for(lock, options_.poll, [&] { return stopping_ || submissions_ != submitted; });
  }
}

void JobQueue::renew_leases() {
  const auto every = std::min(options_.lease / 3, std::chrono::milliseconds(500));
  std::unique_lock lock(mutex_);
  while (!wake_.wait_for(lock, every, [&] { return stopping_; })) {
    std::vector<std::shared_ptr<Control>> running;
    for (const auto& [id, control] : running_) running.push_back(control);
    lock.unlock();
    for (const std::shared_ptr<Control>& control : running) {
      auto kept = store_->renew_job(control->id(), options_.replica, control->done(), options_.lease.count());
      if (kept.ok() && !*kept) control->lose();  // its lease ran out and another replica has it
    }
    lock.lock();
  }
}

void JobQueue::run(storage::JobRow job) {
  const auto shared = std::make_shared<Control>(*this, job.id);
  Control& control = *shared;
  {
    std::lock_guard lock(mutex_);
    running_[job.id] = shared;
  }
  Result<JobOutput> output = Error{"no runner for jobs of kind '" + job.kind + "'"};
  if (const auto runner = runners_.find(job.kind); runner != runners_.end()) {
    try {
      output = runner->second(JobRequest{job.id, job.session, std::move(job.spec), std::move(job.input)}, control);
    } catch (const std::exception& e) {  // a job must not take its worker down with it
      output = Error{std::string("unexpected error: ") + e.what()};
    }
  }
  // The job leaves running_ only once its row says how it ended: a status() read in between
  // would otherwise find neither its live progress nor its end, and report the progress of
  // its last lease renewal (progress going back, then jumping to done).
  struct LeaveRunning {
    JobQueue& queue;
    const std::string& id;
    ~LeaveRunning() {
      std::lock_guard lock(queue.mutex_);
      queue.running_.erase(id);
    }
  } leave{*this, job.id};
  if (control.lost()) return;  // another replica runs it now
  if (!output.ok() && stopping_flag_) {
    (void)store_->release_job(job.id, options_.replica);  // stopped part way: for the next server to run
    return;
  }
  if (output.ok())
    (void)store_->finish_job(job.id, options_.replica, output->bytes, output->content_type, output->filename);
  else
    (void)store_->fail_job(job.id, options_.replica, output.error().message, control.issues_json());
  (void)store_->trim_jobs(kKeptJobs);
}

}  // namespace mien::sessions
