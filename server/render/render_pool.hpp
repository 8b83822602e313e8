// The server's renderers: a fixed number of render workers, each a thread that owns one
// Renderer (its GL context, compiled shaders and uploaded textures). Request threads and the
// export worker hand a job over and wait for its image, so the number of GL contexts is the
// number of workers however many connections come and go.
#pragma once

#include <condition_variable>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "mien/error.hpp"
#include "mien/face_model.hpp"
#include "mien/image.hpp"
#include "mien/parameters.hpp"
#include "mien/render.hpp"

namespace mien::server {

class RenderPool {
 public:
  // `workers` renderers, made by each worker on its first job; `capacity` jobs may wait for
  // one before render() turns new ones away.
  RenderPool(std::shared_ptr<const FaceModel> model, int workers, int capacity,
             ContextKind context = ContextKind::osmesa);
  ~RenderPool();  // finishes the jobs being rendered; queued ones fail with "the server stopped"
  RenderPool(const RenderPool&) = delete;
  RenderPool& operator=(const RenderPool&) = delete;

  // Renders on a worker and waits for it. A full queue is Error{ErrorCode::busy} at once.
  Result<Image> render(const ParameterValues& parameters, const Scene& scene, int width, int height);
  // The same, encoded as `format` by the worker too: the pixels stay in the cache of the core
  // that made them, and the request thread is handed the bytes.
  Result<std::vector<uint8_t>> render_encoded(const ParameterValues& parameters, const Scene& scene, int width,
                                              int height, ImageFormat format);
  // The same, but waits for room in the queue instead of refusing (work that is itself queued,
  // like an export job's frames, rather than a request someone is waiting on).
  Result<Image> render_when_free(const ParameterValues& parameters, const Scene& scene, int width, int height);

  int renderers() const;  // how many renderers exist (at most the number of workers)
  int depth() const;      // jobs waiting or being rendered

 private:
  struct Job;
  std::shared_ptr<Job> make_job(const ParameterValues& parameters, const Scene& scene, int width, int height);
  Status enqueue(const std::shared_ptr<Job>& job, bool wait);
  void work();

  std::shared_ptr<const FaceModel> model_;
  const ContextKind context_;
  const int capacity_;
  mutable std::mutex mutex_;
  std::condition_variable job_ready_, room_;
  std::deque<std::shared_ptr<Job>> queue_;
  int rendering_ = 0;
  int renderers_ = 0;
  bool stopping_ = false;
  std::vector<std::thread> workers_;
};

}  // namespace mien::server
