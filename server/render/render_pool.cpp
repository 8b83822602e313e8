#include "render/render_pool.hpp"

#include <malloc.h>

#include <algorithm>
#include <future>
#include <optional>

namespace mien::server {

struct RenderPool::Job {
  std::shared_ptr<const FaceModel> model;
  ParameterValues parameters;
  Scene scene;
  int width = 0, height = 0;
  std::optional<ImageFormat> encode;  // set: the worker also encodes, into `encoded`
  std::promise<Result<Image>> result;
  std::promise<Result<std::vector<uint8_t>>> encoded;
  // warm_up's jobs: a worker that drew one waits here until every worker has taken one, so
  // that each takes exactly one.
  std::shared_ptr<std::latch> all_taken;

  void fail(const Error& error) {
    if (encode)
      encoded.set_value(error);
    else
      result.set_value(error);
  }
};

RenderPool::RenderPool(int workers, int capacity, ContextKind context) : context_(context), capacity_(capacity) {
  workers_.reserve(size_t(workers));
  for (int i = 0; i < workers; ++i) workers_.emplace_back([this] { work(); });
}

RenderPool::~RenderPool() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  job_ready_.notify_all();
  room_.notify_all();
  for (std::thread& worker : workers_) worker.join();
  for (const auto& job : queue_)
    job->fail(Error{.message = "the server stopped", .code = ErrorCode::busy, .retry_after_seconds = 1});
}

std::shared_ptr<RenderPool::Job> RenderPool::make_job(std::shared_ptr<const FaceModel> model,
                                                      const ParameterValues& parameters, const Scene& scene, int width,
                                                      int height) {
  auto job = std::make_shared<Job>();
  job->model = std::move(model);
  job->parameters = parameters;
  job->scene = scene;
  job->width = width;
  job->height = height;
  return job;
}

Status RenderPool::enqueue(const std::shared_ptr<Job>& job, bool wait) {
  {
    std::unique_lock lock(mutex_);
    // Room means a free queue place: a job is only refused when it would wait behind
    // `capacity_` others.
    auto has_room = [&] { return stopping_ || int(queue_.size()) < capacity_; };
    if (wait) {
      room_.wait(lock, has_room);
    } else if (!has_room()) {
      return Error{.message = "every renderer is busy and the render queue is full",
                   .code = ErrorCode::busy,
                   .retry_after_seconds = 1};
    }
    if (stopping_) return Error{.message = "the server stopped", .code = ErrorCode::busy, .retry_after_seconds = 1};
    queue_.push_back(job);
  }
  job_ready_.notify_one();
  return Status::success();
}

Result<Image> RenderPool::render(std::shared_ptr<const FaceModel> model, const ParameterValues& parameters,
                                 const Scene& scene, int width, int height) {
  auto job = make_job(std::move(model), parameters, scene, width, height);
  auto result = job->result.get_future();
  if (Status s = enqueue(job, false); !s.ok()) return s.error();
  return result.get();
}

Result<Image> RenderPool::render_when_free(std::shared_ptr<const FaceModel> model, const ParameterValues& parameters,
                                           const Scene& scene, int width, int height) {
  auto job = make_job(std::move(model), parameters, scene, width, height);
  auto result = job->result.get_future();
  if (Status s = enqueue(job, true); !s.ok()) return s.error();
  return result.get();
}

Result<std::vector<uint8_t>> RenderPool::render_encoded(std::shared_ptr<const FaceModel> model,
                                                        const ParameterValues& parameters, const Scene& scene,
                                                        int width, int height, ImageFormat format) {
  auto job = make_job(std::move(model), parameters, scene, width, height);
  job->encode = format;
  auto result = job->encoded.get_future();
  if (Status s = enqueue(job, false); !s.ok()) return s.error();
  return result.get();
}

void RenderPool::work() {
  // Made on this thread and used only here: a GL context is current on one thread at a time.
  // The most recently used model's renderer is first.
  std::vector<std::unique_ptr<Renderer>> renderers;
  for (;;) {
    std::shared_ptr<Job> job;
    {
      std::unique_lock lock(mutex_);
      job_ready_.wait(lock, [&] { return stopping_ || !queue_.empty(); });
      if (stopping_) return;
      job = std::move(queue_.front());
      queue_.pop_front();
      ++rendering_;
    }
    room_.notify_one();
    auto same_model = [&](const std::unique_ptr<Renderer>& r) { return &r->model() == job->model.get(); };
    if (auto found = std::find_if(renderers.begin(), renderers.end(), same_model); found != renderers.end()) {
      std::rotate(renderers.begin(), found, found + 1);
    } else {
      auto created = Renderer::create(job->model, context_);
      if (created.ok()) {
        int made = 1;
        if (renderers.size() >= kRenderersPerWorker) {
          renderers.pop_back();  // the least recently used: its GL context goes with it
          // A context's memory goes back to the system, not only to the heap: a server that
          // cycles through many models otherwise keeps the most it ever had (bench/http/memory.mjs).
          ::malloc_trim(0);
          made = 0;
        }
        renderers.insert(renderers.begin(), std::move(created).value());
        std::lock_guard lock(mutex_);
        renderers_ += made;
      } else {
        job->fail(created.error());
      }
    }
    if (!renderers.empty() && same_model(renderers.front())) {
      auto image = renderers.front()->render_parameters(job->parameters, job->scene, job->width, job->height);
      if (!job->encode)
        job->result.set_value(std::move(image));
      else if (!image.ok())
        job->encoded.set_value(image.error());
      else
        job->encoded.set_value(encode_image(*image, *job->encode));
    }
    {
      std::lock_guard lock(mutex_);
      --rendering_;
    }
    if (job->all_taken) job->all_taken->arrive_and_wait();
  }
}

Status RenderPool::warm_up(std::shared_ptr<const FaceModel> model, const ParameterValues& parameters,
                           const Scene& scene, int width, int height) {
  const auto all_taken = std::make_shared<std::latch>(std::ptrdiff_t(workers_.size()));
  std::vector<std::future<Result<Image>>> drawn;
  for (size_t i = 0; i < workers_.size(); ++i) {
    auto job = make_job(model, parameters, scene, width, height);
    job->all_taken = all_taken;
    drawn.push_back(job->result.get_future());
    if (Status s = enqueue(job, true); !s.ok()) return s;
  }
  for (auto& frame : drawn)
    if (auto image = frame.get(); !image.ok()) return image.error();
  return Status::success();
}

int RenderPool::renderers() const {
  std::lock_guard lock(mutex_);
  return renderers_;
}

int RenderPool::depth() const {
  std::lock_guard lock(mutex_);
  return int(queue_.size()) + rendering_;
}

}  // namespace mien::server
