#include "sessions/export_jobs.hpp"

#include <archive.h>
#include <archive_entry.h>

#include "mien/gif_writer.hpp"
#include "mien/image.hpp"
#include "sessions/session_service.hpp"

namespace mien::sessions {
namespace {

// A tar (POSIX ustar) of files in memory, through libarchive.
class TarWriter {
 public:
  TarWriter() : archive_(archive_write_new()) {
    archive_write_set_format_ustar(archive_);
    archive_write_open(archive_, this, nullptr, &TarWriter::write_callback, nullptr);
  }
  ~TarWriter() { archive_write_free(archive_); }

  bool add(const std::string& name, const std::vector<uint8_t>& bytes) {
    archive_entry* entry = archive_entry_new();
    archive_entry_set_pathname(entry, name.c_str());
    archive_entry_set_size(entry, la_int64_t(bytes.size()));
    archive_entry_set_filetype(entry, AE_IFREG);
    archive_entry_set_perm(entry, 0644);
    const bool ok = archive_write_header(archive_, entry) == ARCHIVE_OK &&
                    archive_write_data(archive_, bytes.data(), bytes.size()) == la_ssize_t(bytes.size());
    archive_entry_free(entry);
    return ok;
  }
  std::string finish() {
    archive_write_close(archive_);
    return std::move(out_);
  }

 private:
  static la_ssize_t write_callback(archive*, void* self, const void* buffer, size_t length) {
    static_cast<TarWriter*>(self)->out_.append(static_cast<const char*>(buffer), length);
    return la_ssize_t(length);
  }
  archive* archive_;
  std::string out_;
};

}  // namespace

ExportJobs::ExportJobs(std::shared_ptr<const FaceModel> model, RenderFrame render)
    : model_(std::move(model)), render_(std::move(render)), worker_([this] { work(); }) {}

ExportJobs::~ExportJobs() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
    wake_.notify_all();
  }
  worker_.join();
}

std::string ExportJobs::submit(const std::string& session_id, const std::string& token_sha256, ExportSpec spec) {
  auto job = std::make_shared<Job>();
  job->status.id = random_hex(16);
  job->status.session_id = session_id;
  job->status.token_sha256 = token_sha256;
  job->status.frames_total = frame_count(spec);
  job->spec = std::move(spec);
  std::lock_guard lock(mutex_);
  jobs_[job->status.id] = job;
  order_.push_back(job->status.id);
  queue_.push_back(job);
  trim();
  wake_.notify_one();
  return job->status.id;
}

long ExportJobs::frame_count(const ExportSpec& spec) {
  const double step = spec.fps > 0 ? spec.animation.fps / spec.fps : 1.0;
  return long(std::floor((spec.to - spec.from) / step + 1e-9)) + 1;
}

void ExportJobs::trim() {
  while (order_.size() > kKeptJobs) {
    const auto oldest = jobs_.find(order_.front());
    if (oldest != jobs_.end() &&
        (oldest->second->status.state == "queued" || oldest->second->status.state == "running"))
      break;  // never drop unfinished work
    if (oldest != jobs_.end()) jobs_.erase(oldest);
    order_.pop_front();
  }
}

std::optional<JobStatus> ExportJobs::status(const std::string& id) const {
  std::lock_guard lock(mutex_);
  const auto found = jobs_.find(id);
  if (found == jobs_.end()) return std::nullopt;
  return found->second->status;
}

std::optional<std::shared_ptr<const std::string>> ExportJobs::result(const std::string& id) const {
  std::lock_guard lock(mutex_);
  const auto found = jobs_.find(id);
  if (found == jobs_.end() || found->second->status.state != "done") return std::nullopt;
  return found->second->result;
}

size_t ExportJobs::queued() const {
  std::lock_guard lock(mutex_);
  return queue_.size();
}

void ExportJobs::work() {
  for (;;) {
    std::shared_ptr<Job> job;
    {
      std::unique_lock lock(mutex_);
      wake_.wait(lock, [&] { return stopping_ || !queue_.empty(); });
      if (stopping_) return;
      job = queue_.front();
      queue_.pop_front();
      job->status.state = "running";
    }
    run(*job);
  }
}

void ExportJobs::run(Job& job) {
  auto fail = [&](const std::string& message) {
    std::lock_guard lock(mutex_);
    job.status.state = "failed";
    job.status.error = message;
  };
  const ExportSpec& spec = job.spec;
  auto clip = AnimationClip::compile(spec.animation, *model_, spec.base, spec.scene.light);
  if (!clip.ok()) return fail(clip.error().message);
  // Frames stream into the file: memory stays one frame.
  const double fps = spec.fps > 0 ? spec.fps : spec.animation.fps, step = spec.animation.fps / fps;
  GifWriter gif(spec.width, spec.height, fps);
  std::optional<WebmWriter> webm;
  if (spec.format == JobFormat::webm) {
    VideoOptions video = spec.video;
    video.width = spec.width;
    video.height = spec.height;
    video.fps = fps;
    webm.emplace(video, spec.sound);
  }
  TarWriter tar;
  SampledFrame sampled;
  sampled.parameters.resize(model_->parameters.size());
  for (long i = 0; i < job.status.frames_total; ++i) {
    {
      std::lock_guard lock(mutex_);
      if (stopping_) return fail("the server stopped");
    }
    clip->sample_into(spec.from + double(i) * step, sampled);
    Scene scene = spec.scene;
    scene.light = sampled.light;
    auto image = render_(sampled.parameters, scene, spec.width, spec.height);
    if (!image.ok()) return fail(image.error().message);
    if (webm) {
      if (Status s = webm->add(*image); !s.ok()) return fail(s.error().message);
    } else if (spec.format == JobFormat::gif) {
      if (Status s = gif.add(*image); !s.ok()) return fail(s.error().message);
    } else {
      auto png = encode_image(*image, ImageFormat::png);
      if (!png.ok()) return fail(png.error().message);
      char name[32];
      std::snprintf(name, sizeof name, "frame-%05ld.png", i);
      if (!tar.add(name, *png)) return fail("could not write the tar");
    }
    std::lock_guard lock(mutex_);
    job.status.frames_done = i + 1;
  }
  std::string bytes;
  if (spec.format == JobFormat::png_frames) {
    bytes = tar.finish();
  } else {
    auto finished = webm ? webm->finish() : gif.finish();
    if (!finished.ok()) return fail(finished.error().message);
    bytes.assign(finished->begin(), finished->end());
  }
  std::lock_guard lock(mutex_);
  job.result = std::make_shared<const std::string>(std::move(bytes));
  job.status.result_bytes = job.result->size();
  switch (spec.format) {
    case JobFormat::gif:
      job.status.content_type = "image/gif";
      job.status.filename = "animation.gif";
      break;
    case JobFormat::webm:
      job.status.content_type = "video/webm";
      job.status.filename = "animation.webm";
      break;
    case JobFormat::png_frames:
      job.status.content_type = "application/x-tar";
      job.status.filename = "frames.tar";
      break;
  }
  job.status.state = "done";
}

}  // namespace mien::sessions
