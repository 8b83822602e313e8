// Export jobs: an animation rendered to a WebM video with sound, a GIF or a tar of PNG frames on
// a worker thread, with progress to poll and a result to download. Results stay in memory; the oldest finished jobs
// are dropped past kKeptJobs.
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

#include "mien/animation.hpp"
#include "mien/audio.hpp"
#include "mien/face_model.hpp"
#include "mien/render.hpp"
#include "mien/webm_writer.hpp"

namespace mien::sessions {

inline constexpr size_t kKeptJobs = 32;
inline constexpr long kMaxJobFrames = 3000;  // 2 minutes at 25 fps

enum class JobFormat { gif, png_frames, webm };

struct ExportSpec {
  JobFormat format = JobFormat::gif;
  int width = 256, height = 256;
  double from = 0, to = 0;          // the animation's frames, inclusive
  double fps = 0;                   // output frames per second; 0: the animation's (one per frame)
  VideoOptions video;               // webm: quality and speed (its size and fps are set from the above)
  std::optional<SoundTrack> sound;  // webm: the sound from `from` on; none, no audio track
  Animation animation;
  ParameterValues base;
  Scene scene;
};

struct JobStatus {
  std::string id;
  std::string session_id;
  std::string token_sha256;      // the creating session's: the same bearer token reads the job
  std::string state = "queued";  // queued, running, done, failed
  long frames_done = 0, frames_total = 0;
  std::string error;
  std::string content_type, filename;
  size_t result_bytes = 0;
};

// Renders one frame; the server passes its render pool's, so export frames take turns with
// interactive ones on the same renderers.
using RenderFrame = std::function<Result<Image>(const ParameterValues&, const Scene&, int width, int height)>;

class ExportJobs {
 public:
  ExportJobs(std::shared_ptr<const FaceModel> model, RenderFrame render);
  ~ExportJobs();  // finishes the running job, drops the queued ones

  std::string submit(const std::string& session_id, const std::string& token_sha256, ExportSpec spec);
  // How many frames a spec renders.
  static long frame_count(const ExportSpec& spec);
  std::optional<JobStatus> status(const std::string& id) const;
  // The finished file; nullopt unless the job is done.
  std::optional<std::shared_ptr<const std::string>> result(const std::string& id) const;
  size_t queued() const;

 private:
  struct Job {
    JobStatus status;
    ExportSpec spec;
    std::shared_ptr<const std::string> result;
  };
  void work();
  void run(Job& job);
  void trim();  // with mutex_ held

  std::shared_ptr<const FaceModel> model_;
  RenderFrame render_;
  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::map<std::string, std::shared_ptr<Job>> jobs_;
  std::deque<std::string> order_;  // submission order, for trimming
  std::deque<std::shared_ptr<Job>> queue_;
  bool stopping_ = false;
  std::thread worker_;
};

}  // namespace mien::sessions
