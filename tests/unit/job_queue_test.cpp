// The job queue's workers and its lease renewal, on a real database file.
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <system_error>
#include <thread>

#include <unistd.h>
#include "sessions/job_queue.hpp"
#include "storage/store.hpp"

namespace mien::sessions {
namespace {

TEST(JobQueue, LeasesAreRenewedSafelyWhileJobsEndUnderThem) {
  // Renewal reads each running job's control from another thread: a job ending meanwhile used
  // to free it under the renewal (a use after free the sanitizer build caught in CI). A lease
  // this short renews every millisecond, so hundreds of short jobs end while it runs.
  const auto dir = std::filesystem::temp_directory_path() / ("mien-jobs-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  struct RemovedLast {  // declared first, so destroyed after the queue and the store that use it
    std::filesystem::path dir;
    ~RemovedLast() {
      std::error_code ignored;
      std::filesystem::remove_all(dir, ignored);
    }
  } removed{dir};
  auto store = storage::Store::open((dir / "mien.sqlite3").string());
  ASSERT_TRUE(store.ok()) << store.error().message;
  std::shared_ptr<storage::Store> shared = std::move(store).value();
  JobQueue queue(
      shared,
      JobQueueOptions{.replica = "test", .lease = std::chrono::milliseconds(3), .poll = std::chrono::milliseconds(5)});
  queue.handle("quick", [](const JobRequest&, JobControl& control) -> Result<JobOutput> {
    control.progress(1);
    std::this_thread::sleep_for(std::chrono::microseconds(200));
    return JobOutput{"done", "text/plain", "done.txt"};
  });
  queue.start();
  std::vector<std::string> ids;
  for (int i = 0; i < 200; ++i) {
    auto id = queue.submit("quick", JobLane::speech, "session", "", 1, "{}");
    ASSERT_TRUE(id.ok()) << id.error().message;
    ids.push_back(*id);
  }
  for (int i = 0; i < 2000 && queue.pending(JobLane::speech) > 0; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  EXPECT_EQ(queue.pending(JobLane::speech), 0u);
  size_t done = 0;
  for (const std::string& id : ids)
    if (auto s = queue.status(id); s && s->state == "done") ++done;
  EXPECT_GE(done, std::min<size_t>(ids.size(), kKeptJobs)) << "finished jobs past the kept ones are trimmed";
}

}  // namespace
}  // namespace mien::sessions
