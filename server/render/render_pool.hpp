// The server's renderers: a fixed number of render workers, each a thread that owns a Renderer
// (its GL context, compiled shaders and uploaded textures) for each of the last few models it drew.
// Request threads and the export worker hand a job over and wait for its image, so the number
// of GL contexts is bounded however many connections come and go.
#pragma once

#include <condition_variable>
#include <deque>
#include <functional>
#include <latch>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "mien/base/error.hpp"
#include "mien/media/image.hpp"
#include "mien/model/face_model.hpp"
#include "mien/model/parameters.hpp"
#include "mien/render/render.hpp"

namespace mien::server {

class RenderPool {
 public:
  // `workers` render threads, each making a model's renderer on its first job for it (and
  // keeping kRenderersPerWorker, the most recently used); `capacity` jobs may wait for a worker
  // before render() turns new ones away.
  RenderPool(int workers, int capacity, ContextKind context = ContextKind::osmesa);
  static constexpr size_t kRenderersPerWorker = 3;
  ~RenderPool();  // finishes the jobs being rendered; queued ones fail with "the server stopped"
  RenderPool(const RenderPool&) = delete;
  RenderPool& operator=(const RenderPool&) = delete;

  // Renders on a worker and waits for it. A full queue is Error{ErrorCode::busy} at once.
  Result<Image> render(std::shared_ptr<const FaceModel> model, const ParameterValues& parameters, const Scene& scene,
                       int width, int height);
  // The same, encoded as `format` by the worker too: the pixels stay in the cache of the core
  // that made them, and the request thread is handed the bytes.
  Result<std::vector<uint8_t>> render_encoded(std::shared_ptr<const FaceModel> model, const ParameterValues& parameters,
                                              const Scene& scene, int width, int height, ImageFormat format);
  // The same, but waits for room in the queue instead of refusing (work that is itself queued,
  // like an export job's frames, rather than a request someone is waiting on).
  Result<Image> render_when_free(std::shared_ptr<const FaceModel> model, const ParameterValues& parameters,
                                 const Scene& scene, int width, int height);

  // Has every worker make `model`'s renderer and draw one frame of it (its GL context made, its
  // shaders compiled by LLVM, its textures uploaded), and waits for all of them: `mien serve`
  // does this before it answers, so that the first frame a client asks for is not the slow one.
  Status warm_up(std::shared_ptr<const FaceModel> model, const ParameterValues& parameters, const Scene& scene,
                 int width, int height);

  int renderers() const;  // how many renderers exist (at most kRenderersPerWorker per worker)
  int depth() const;      // jobs waiting or being rendered

 private:
  struct Job;
  std::shared_ptr<Job> make_job(std::shared_ptr<const FaceModel> model, const ParameterValues& parameters,
                                const Scene& scene, int width, int height);
  Status enqueue(const std::shared_ptr<Job>& job, bool wait);
  void work();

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
